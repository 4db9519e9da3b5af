"""Frames and rotations about the table axis (pure functions over numbers, mm and rad)."""

from __future__ import annotations

import math
from collections.abc import Sequence

Vec = tuple[float, float, float]


def normalised(v: Sequence[float]) -> Vec:
    n = math.sqrt(sum(c * c for c in v))
    if n == 0:
        raise ValueError("a direction cannot be zero")
    return (v[0] / n, v[1] / n, v[2] / n)


def rotate_about_axis(p: Sequence[float], origin: Sequence[float], direction: Sequence[float],
                      angle_rad: float) -> Vec:
    """`p` turned by `angle_rad` right-handedly about the axis through `origin` along
    `direction` (Rodrigues' rotation formula)."""
    k = normalised(direction)
    v = (p[0] - origin[0], p[1] - origin[1], p[2] - origin[2])
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    dot = k[0] * v[0] + k[1] * v[1] + k[2] * v[2]
    cross = (k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0])
    return tuple(origin[i] + v[i] * c + cross[i] * s + k[i] * dot * (1 - c)  # type: ignore[return-value]
                 for i in range(3))


def machine_to_table(p: Sequence[float], origin: Sequence[float], direction: Sequence[float],
                     table_angle_rad: float) -> Vec:
    """A machine-frame point in the table's frame when the table stands at `table_angle_rad`:
    the point turned back by the table angle, relative to the axis origin O_R."""
    q = rotate_about_axis(p, origin, direction, -table_angle_rad)
    return (q[0] - origin[0], q[1] - origin[1], q[2] - origin[2])


def table_to_machine(q: Sequence[float], origin: Sequence[float], direction: Sequence[float],
                     table_angle_rad: float) -> Vec:
    """The inverse of `machine_to_table`: a point of the table's frame (relative to O_R)
    where it lies in the machine frame when the table stands at `table_angle_rad`."""
    p = (origin[0] + q[0], origin[1] + q[1], origin[2] + q[2])
    return rotate_about_axis(p, origin, direction, table_angle_rad)
