"""Reproducible random draws keyed by (seed, experiment, stream, image, trial).

Every draw of selfcal comes from a ``numpy.random.Generator`` (PCG64) seeded by a
``SeedSequence`` whose spawn key is (experiment, stream, image, block), with ``block =
trial // BLOCK_TRIALS``: trial ``j`` always takes row ``j % BLOCK_TRIALS`` of its block's draws.
So a trial's numbers depend only on (seed, experiment, stream, image, trial): never on how many
trials are run, in what chunks, on how many threads, or on how many images the run has (the
motion of image k is the same in a 3-image and a 6-image run).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK_TRIALS", "generator_for", "trial_draws"]

#: Trials per generator: large enough that building generators costs nothing next to the draws,
#: small enough that a short run draws little it does not use.
BLOCK_TRIALS = 1024


def _word(text: str) -> int:
    """A stable 32-bit integer for a name (Python's hash() is salted per process)."""
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:4], "little")


def generator_for(seed: int, experiment: str, stream: str, image: int, block: int) -> np.random.Generator:
    """The generator of one block of trials."""
    sequence = np.random.SeedSequence(
        entropy=int(seed), spawn_key=(_word(experiment), _word(stream), int(image), int(block))
    )
    return np.random.Generator(np.random.PCG64(sequence))


Sampler = Callable[[np.random.Generator, tuple[int, ...]], NDArray[np.float64]]


def _standard_normal(g: np.random.Generator, shape: tuple[int, ...]) -> NDArray[np.float64]:
    return g.standard_normal(shape)


def _uniform(g: np.random.Generator, shape: tuple[int, ...]) -> NDArray[np.float64]:
    return g.random(shape)


SAMPLERS: dict[str, Sampler] = {"normal": _standard_normal, "uniform": _uniform}


def trial_draws(
    seed: int,
    experiment: str,
    stream: str,
    image: int,
    shape: tuple[int, ...],
    start: int,
    stop: int,
    law: str = "normal",
) -> NDArray[np.float64]:
    """Draws (stop - start, *shape) for trials ``start .. stop-1`` of one image and stream.

    ``law`` is ``"normal"`` (standard normal) or ``"uniform"`` (on [0, 1)).
    """
    if law not in SAMPLERS:
        raise ValueError(f"law: expected one of {sorted(SAMPLERS)} but got {law!r}")
    if not 0 <= start <= stop:
        raise ValueError(f"start, stop: expected 0 <= start <= stop but got {start}, {stop}")
    sampler = SAMPLERS[law]
    out = np.empty((stop - start,) + shape)
    first, last = start // BLOCK_TRIALS, (stop - 1) // BLOCK_TRIALS if stop > start else -1
    for block in range(first, last + 1):
        values = sampler(generator_for(seed, experiment, stream, image, block), (BLOCK_TRIALS,) + shape)
        lo = max(start, block * BLOCK_TRIALS)
        hi = min(stop, (block + 1) * BLOCK_TRIALS)
        out[lo - start : hi - start] = values[lo - block * BLOCK_TRIALS : hi - block * BLOCK_TRIALS]
    return out
