"""Named random streams, all following from the scene's seed.

Each part of the machine draws from its own stream, so adding a draw in one part never
shifts the numbers of another; the same scene, seed and sequence of commands therefore
give byte-identical images and identical readings.
"""

from __future__ import annotations

import numpy as np

_STREAMS = {"axis X": 1, "axis Y": 2, "axis Z": 3, "table": 4, "optics": 5, "pixels": 6}


def stream(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, _STREAMS[name]])
