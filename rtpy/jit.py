"""The two numba decorators every kernel in rtpy uses.

`scalar` compiles a small pure helper (one ray, one primitive); `kernel` compiles a
stage that loops over a batch with `prange`. Both cache to disk so a warm start
skips compilation, and both use numpy's error model so x/0 gives inf, not an
exception (numba #1256). fastmath stays off: it deletes NaN/inf checks that the
geometry relies on (NUMERICS.md §8). With NUMBA_DISABLE_JIT=1 everything runs as
plain Python, so a reader can step through a kernel in a debugger.
"""
import os

# OpenMP threads that spin between parallel regions steal the core the other
# thread needs whenever the machine has any other load: measured 2.6 s instead of
# 0.33 s for a 256² render. Sleeping threads cost a few µs per stage instead.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402  (after the environment it reads)

scalar = numba.njit(cache=True, error_model="numpy", nogil=True)
# `scalar` inlined at numba-IR level, for small hot helpers that take arrays: inside
# the caller's loop numba's refcount pruning then drops the per-call reference-count
# increments and decrements of the array arguments (atomic operations that cost as
# much as a whole BVH node visit).
inline_scalar = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")
kernel = numba.njit(cache=True, error_model="numpy", parallel=True, nogil=True)
