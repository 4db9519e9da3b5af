"""Quantities with dimensions: the unit algebra of the language.

A dimension is a vector of rational exponents over four base dimensions: length, angle,
image distance (pixels) and time. Angle is kept as a dimension of its own so that
`mm + deg` is an error and `deg` never silently mixes with a plain number. Values are
held in base units (mm, rad, px, s) and shown in display units (mm, deg, px, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

BASE_NAMES = ("length", "angle", "pixel", "time")
DISPLAY_UNITS = ("mm", "deg", "px", "s")  # what a base dimension is shown in
_DISPLAY_FACTORS = (1.0, math.pi / 180.0, 1.0, 1.0)  # display unit in base units


class DimensionError(Exception):
    """An operation mixed quantities whose dimensions do not allow it."""


@dataclass(frozen=True)
class Dimension:
    length: Fraction = Fraction(0)
    angle: Fraction = Fraction(0)
    pixel: Fraction = Fraction(0)
    time: Fraction = Fraction(0)

    @property
    def exponents(self) -> tuple[Fraction, ...]:
        return (self.length, self.angle, self.pixel, self.time)

    @classmethod
    def of(cls, exponents: tuple[Fraction, ...]) -> Dimension:
        return cls(*exponents)

    def __mul__(self, other: Dimension) -> Dimension:
        pairs = zip(self.exponents, other.exponents, strict=True)
        return Dimension.of(tuple(a + b for a, b in pairs))

    def __truediv__(self, other: Dimension) -> Dimension:
        pairs = zip(self.exponents, other.exponents, strict=True)
        return Dimension.of(tuple(a - b for a, b in pairs))

    def __pow__(self, power: Fraction) -> Dimension:
        return Dimension.of(tuple(a * power for a in self.exponents))

    @property
    def is_dimensionless(self) -> bool:
        return not any(self.exponents)

    def display_factor(self) -> float:
        """How many base units one display unit of this dimension is (e.g. deg → π/180)."""
        factor = 1.0
        for exponent, base in zip(self.exponents, _DISPLAY_FACTORS, strict=True):
            factor *= base ** float(exponent)
        return factor

    def __str__(self) -> str:
        return display_unit(self)


DIMENSIONLESS = Dimension()
LENGTH = Dimension(length=Fraction(1))
ANGLE = Dimension(angle=Fraction(1))
PIXEL = Dimension(pixel=Fraction(1))
TIME = Dimension(time=Fraction(1))


@dataclass(frozen=True)
class Unit:
    """A named unit: `factor` base units of `dimension`."""

    name: str
    factor: float
    dimension: Dimension


_SIMPLE_UNITS: dict[str, Unit] = {
    u.name: u
    for u in (
        Unit("nm", 1e-6, LENGTH),
        Unit("um", 1e-3, LENGTH),
        Unit("µm", 1e-3, LENGTH),
        Unit("μm", 1e-3, LENGTH),
        Unit("mm", 1.0, LENGTH),
        Unit("m", 1e3, LENGTH),
        Unit("rad", 1.0, ANGLE),
        Unit("deg", math.pi / 180.0, ANGLE),
        Unit("arcsec", math.pi / 648000.0, ANGLE),
        Unit("px", 1.0, PIXEL),
        Unit("ms", 1e-3, TIME),
        Unit("s", 1.0, TIME),
    )
}
UNIT_NAMES: tuple[str, ...] = tuple(_SIMPLE_UNITS)


def lookup_unit(text: str) -> Unit:
    """A unit from its written form: a simple unit or a ratio `a/b` (`um/px`, `deg/s`)."""
    parts = text.split("/")
    if len(parts) > 2 or not all(parts):
        raise DimensionError(f"unknown unit '{text}'")
    units = []
    for part in parts:
        unit = _SIMPLE_UNITS.get(part)
        if unit is None:
            known = ", ".join(n for n in UNIT_NAMES if n != "μm")
            raise DimensionError(f"unknown unit '{part}' (known units: {known})")
        units.append(unit)
    if len(units) == 1:
        return units[0]
    num, den = units
    return Unit(text, num.factor / den.factor, num.dimension / den.dimension)


def display_unit(dim: Dimension) -> str:
    """The unit a quantity of `dim` is shown in: `mm`, `deg`, `mm/px`, `mm^2`, `1`."""
    num: list[str] = []
    den: list[str] = []
    for exponent, name in zip(dim.exponents, DISPLAY_UNITS, strict=True):
        if exponent == 0:
            continue
        side = num if exponent > 0 else den
        magnitude = abs(exponent)
        side.append(name if magnitude == 1 else f"{name}^{_format_exponent(magnitude)}")
    if not num and not den:
        return "1"
    text = "·".join(num) if num else "1"
    if den:
        text += "/" + ("·".join(den) if len(den) == 1 else "(" + "·".join(den) + ")")
    return text


def _format_exponent(exponent: Fraction) -> str:
    return str(exponent.numerator) if exponent.denominator == 1 else f"({exponent})"


def add_dimension(left: Dimension, right: Dimension, op: str) -> Dimension:
    """The dimension of `left op right` for + and −, comparisons, min/max: both the same."""
    if left != right:
        raise DimensionError(
            f"cannot {_VERBS.get(op, 'combine')} {_named(left)} and {_named(right)}"
        )
    return left


def _named(dim: Dimension) -> str:
    return "a plain number" if dim.is_dimensionless else display_unit(dim)


_VERBS = {"+": "add", "-": "subtract", "compare": "compare"}


def power_dimension(base: Dimension, exponent: float) -> Dimension:
    """The dimension of base^exponent; a dimensioned base needs a rational exponent."""
    if base.is_dimensionless:
        return base
    fraction = Fraction(exponent).limit_denominator(12)
    if abs(float(fraction) - exponent) > 1e-12:
        raise DimensionError(
            f"cannot raise {display_unit(base)} to the non-rational power {exponent:g}"
        )
    return base**fraction


@dataclass(frozen=True)
class Quantity:
    """A number with a dimension, held in base units (mm, rad, px, s)."""

    value: float
    dim: Dimension = DIMENSIONLESS

    @classmethod
    def of(cls, number: float, unit: str | None) -> Quantity:
        if unit is None:
            return cls(float(number))
        u = lookup_unit(unit)
        return cls(float(number) * u.factor, u.dimension)

    def to(self, unit: str) -> float:
        """The magnitude in `unit`, which must be of the same dimension."""
        u = lookup_unit(unit)
        if u.dimension != self.dim:
            raise DimensionError(f"cannot express {display_unit(self.dim)} in {unit}")
        return self.value / u.factor

    @property
    def display_value(self) -> float:
        return self.value / self.dim.display_factor()

    def __str__(self) -> str:
        unit = display_unit(self.dim)
        return f"{self.display_value:.10g}" + ("" if unit == "1" else f" {unit}")


SUFFIX_UNITS = ("nm", "um", "mm", "m", "deg", "rad", "arcsec", "px", "s", "ms")
"""A value named `..._um` is reported in µm, `..._deg` in degrees, and so on."""


def suffix_unit(name: str) -> str | None:
    """The unit a name's suffix asks its value to be shown in (`u1_um` → `um`)."""
    head, sep, tail = name.rpartition("_")
    return tail if sep and head and tail in SUFFIX_UNITS else None


def suffix_mismatch(name: str, dim: Dimension) -> str | None:
    """Why a value of `dim` cannot be named `name` (`x_deg` holding a length), if it cannot:
    the one rule the checker and the interpreter both apply."""
    unit = suffix_unit(name)
    if unit is None or lookup_unit(unit).dimension == dim:
        return None
    shown = "µm" if unit == "um" else unit
    return f"'{name}' says {shown} but its value is {in_unit(dim)}"


def in_unit(dim: Dimension) -> str:
    """A quantity of `dim` in a message's words: "a plain number", "in mm"."""
    return "a plain number" if dim.is_dimensionless else f"in {display_unit(dim)}"
