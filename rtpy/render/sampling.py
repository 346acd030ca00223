"""Deterministic jitter: a counter-based hash of (pixel, sample, dimension).

No generator state is shared between threads, so the same scene and options give
the same image bytes whatever the thread count (SPEC.md "Rendering behaviour").
The mixer is SplitMix64's finaliser (Steele, Lea, Flood 2014). A seed (--seed) gives
another pattern, as deterministic: it enters as the high bits of the last counter
(`salt`), so seed 0 is the pattern without one.
"""
import numpy as np

from ..jit import scalar

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@scalar
def mix64(z):
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@scalar
def uniform(a, b, c):
    """A float in [0, 1) determined by three non-negative integer counters."""
    z = mix64(np.uint64(a) * _GOLDEN + np.uint64(b))
    z = mix64(z + np.uint64(c) * _GOLDEN)
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# a sample's dimension counters stay below this; a seed (0 .. options.MAX_SEED) counts in
# its multiples
DIMENSIONS = 2 ** 32


def salt(seed: int) -> int:
    """What a seed adds to every dimension counter: its own range of them."""
    return seed * DIMENSIONS


def samples_per_side(level: int) -> int:
    """-a level → an n×n stratified grid per pixel: 1, 2, 4, 8 (1, 4, 16, 64 rays)."""
    return 1 << level
