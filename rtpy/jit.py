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

try:  # numba internals; without them kernels cache the ordinary way
    from numba.core.caching import FunctionCache
    from numba.core.dispatcher import Dispatcher
    from numba.core.runtime.nrt import rtsys
    _WARM_START = all(hasattr(FunctionCache, name) for name in
                      ("_load_overload", "_guard_against_spurious_io_errors")) \
        and hasattr(rtsys, "_init")
except ImportError:  # pragma: no cover
    _WARM_START = False


if _WARM_START:
    class WarmStartCache(FunctionCache):
        """numba's on-disk cache of one function, opened when first used, and loading
        without first refreshing numba's registries (docs/architecture.md, "Start-up").

        `FunctionCache.load_overload` begins with `target_context.refresh()`, which
        imports and installs every typing and lowering registry numba has: 0.13 s on
        the first cached kernel of a process, a quarter of a warm render's start-up. A
        cached kernel is machine code that needs none of them, only numba's runtime
        (NRT) for the arrays it allocates, so that alone is initialised here. A
        compilation (a cache miss, a new signature) refreshes the registries itself
        (numba's `CompilerBase`). Opening the cache late also skips locating the
        cache folder (a test file written there) for the ~160 functions that a render
        never calls from Python."""

        def __init__(self, py_func):
            self._py_func = py_func
            self._name = repr(py_func)
            self._enabled = True
            self._opened = False

        def _open(self):
            if not self._opened:
                enabled = self._enabled
                FunctionCache.__init__(self, self._py_func)
                self._enabled = enabled
                self._opened = True

        def load_overload(self, sig, target_context):
            self._open()
            if not rtsys._init:
                rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

        def save_overload(self, sig, data):
            self._open()
            super().save_overload(sig, data)

        def flush(self):
            self._open()
            super().flush()

        @property
        def cache_path(self):
            self._open()
            return self._cache_path


def _njit(**options):
    """numba.njit(cache=True, **options), with a `WarmStartCache` where numba has one."""
    if not _WARM_START:
        return numba.njit(cache=True, **options)

    def decorate(function):
        compiled = numba.njit(**options)(function)
        if isinstance(compiled, Dispatcher):  # not under NUMBA_DISABLE_JIT=1
            compiled._cache = WarmStartCache(compiled.py_func)
        return compiled
    return decorate


scalar = _njit(error_model="numpy", nogil=True)
# `scalar` inlined at numba-IR level, for small hot helpers that take arrays: inside
# the caller's loop numba's refcount pruning then drops the per-call reference-count
# increments and decrements of the array arguments (atomic operations that cost as
# much as a whole BVH node visit).
inline_scalar = _njit(error_model="numpy", nogil=True, inline="always")
kernel = _njit(error_model="numpy", parallel=True, nogil=True)
