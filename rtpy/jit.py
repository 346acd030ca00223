"""The two numba decorators every kernel in rtpy uses.

`scalar` compiles a small pure helper (one ray, one primitive); `kernel` compiles a
stage that loops over a batch with `prange`. Both cache to disk so a warm start
skips compilation (loading through `rtpy/warm_start.py`), and both use numpy's error
model so x/0 gives inf, not an exception (numba #1256). fastmath stays off: it deletes
NaN/inf checks that the geometry relies on (NUMERICS.md §8). With NUMBA_DISABLE_JIT=1
everything runs as plain Python, so a reader can step through a kernel in a debugger.
"""
import os

# OpenMP threads that spin between parallel regions steal the core the other
# thread needs whenever the machine has any other load: measured 2.6 s instead of
# 0.33 s for a 256² render. Sleeping threads cost a few µs per stage instead.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402  (after the environment it reads)

from numba.core.dispatcher import Dispatcher  # noqa: E402

from . import warm_start  # noqa: E402


def _njit(**options):
    """numba.njit(cache=True, **options), with a `WarmStartCache` where numba has one."""
    if not warm_start.WARM_START:
        return numba.njit(cache=True, **options)

    def decorate(function):
        compiled = numba.njit(**options)(function)
        if isinstance(compiled, Dispatcher):  # not under NUMBA_DISABLE_JIT=1
            compiled._cache = warm_start.WarmStartCache(compiled.py_func)
        return compiled
    return decorate


scalar = _njit(error_model="numpy", nogil=True)
# `scalar` inlined at numba-IR level, for small hot helpers that take arrays: inside
# the caller's loop numba's refcount pruning then drops the per-call reference-count
# increments and decrements of the array arguments (atomic operations that cost as
# much as a whole BVH node visit).
inline_scalar = _njit(error_model="numpy", nogil=True, inline="always")
kernel = _njit(error_model="numpy", parallel=True, nogil=True)


def set_threads(n: int) -> None:
    """Run kernels on at most n threads (no more than numba started with). Here, so that
    the command line needs no numba of its own: a file that imports numba is part of
    every kernel's cache stamp (warm_start.KERNEL_SOURCES), and an edit of it would
    compile them all again."""
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def threads() -> int:
    """The number of threads kernels run on."""
    return numba.get_num_threads()
