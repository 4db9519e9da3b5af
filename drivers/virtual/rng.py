"""Named random streams: the machine's own draws from its seed, the run's noise from the run's.

A scene has two seeds (docs/virtual-machine.md). The machine seed fixes what a physical
machine and its artifacts are: each scale's error, the table's systematic error, the true
pixel size and roll, where each face samples its texture. The run seed fixes what changes
from run to run on that machine: where an axis comes to rest, the table's random error, the
pixels' noise. Each part draws from its own stream, so adding a draw in one part never shifts
the numbers of another; the same scene, seeds and sequence of commands therefore give
byte-identical images and identical readings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_MACHINE_STREAMS = {"axis X": 1, "axis Y": 2, "axis Z": 3, "table": 4, "optics": 5}
_RUN_STREAMS = {"axis X": 11, "axis Y": 12, "axis Z": 13, "table": 14, "pixels": 6}


@dataclass(frozen=True)
class Seeds:
    """The scene's two seeds: `machine` (what the machine is) and `run` (what it does)."""

    machine: int
    run: int

    def machine_stream(self, name: str) -> np.random.Generator:
        """What one part of the machine is: drawn once, the same in every run on it."""
        return np.random.default_rng([self.machine, _MACHINE_STREAMS[name]])

    def run_stream(self, name: str) -> np.random.Generator:
        """What one part of the machine does in this run: its scatter and noise."""
        return np.random.default_rng([self.run, _RUN_STREAMS[name]])
