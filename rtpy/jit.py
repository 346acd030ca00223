"""The numba decorators every kernel in rtpy uses, stack arrays, and the clock of the
seconds numba spends compiling (which a render reports apart from its stages).

`scalar` compiles a small pure helper (one ray, one primitive); `kernel` compiles a
stage that loops over a batch with `prange`. Both cache to disk so a warm start
skips compilation (loading through `rtpy/warm_start.py`), and both use numpy's error
model so x/0 gives inf, not an exception (numba #1256). fastmath stays off: it deletes
NaN/inf checks that the geometry relies on (NUMERICS.md §8). With NUMBA_DISABLE_JIT=1
everything runs as plain Python, so a reader can step through a kernel in a debugger.

A `scalar` keeps no reference counts (numba's NRT off): numba's calling convention has
a function take a reference to each array argument as it starts and drop it as it
returns, two atomic operations per array per call, and a per-ray helper such as
`render/intersect.py: trace_packet` takes 23 arrays. Two threads that count on the
same arrays (the scene's) also pass their cache lines back and forth. So a `scalar`
may not make arrays; its scratch comes from `stack_array`, and the few helpers that
do make arrays (the BVH build, the sorts) are `allocating_scalar`s
(docs/architecture.md, "Reference counts").
"""
import os
import time
from contextlib import contextmanager

# OpenMP threads that spin between parallel regions steal the core the other
# thread needs whenever the machine has any other load: measured 2.6 s instead of
# 0.33 s for a 256² render. Sleeping threads cost a few µs per stage instead.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402  (after the environment it reads)

import numpy as np  # noqa: E402
from llvmlite import ir  # noqa: E402
from numba.core import event  # noqa: E402
from numba.core.cpu import CPUTargetOptions  # noqa: E402
from numba.core.dispatcher import Dispatcher  # noqa: E402
from numba.extending import intrinsic  # noqa: E402
from numba.np.arrayobj import populate_array  # noqa: E402

from . import warm_start  # noqa: E402


def _njit(**options):
    """numba.njit(cache=True, **options), with a `WarmStartCache` where numba has one,
    compiled once per argument types (`_typed_without_literals`)."""
    def decorate(function):
        compiled = numba.njit(cache=not warm_start.WARM_START, **options)(function)
        if isinstance(compiled, Dispatcher):  # not under NUMBA_DISABLE_JIT=1
            if warm_start.WARM_START:
                compiled._cache = warm_start.WarmStartCache(compiled.py_func)
            _typed_without_literals(compiled)
        return compiled
    return decorate


def _typed_without_literals(compiled):
    """Have calls from compiled code type their arguments as plain types. numba types
    a constant argument as a literal (`Literal[bool](True)`, `Literal[int](0)`) and
    compiles the callee once more for it: `trace_ray(..., True, ...)` in the shadow
    kernel beside `trace_ray(..., first_hit, ...)` in `_trace_kernel` had cost a first
    render 12 s of compiling."""
    get_call_template = compiled.get_call_template

    def get_plain_call_template(args, kws):
        return get_call_template(tuple(numba.types.unliteral(a) for a in args),
                                 {k: numba.types.unliteral(v) for k, v in kws.items()})
    compiled.get_call_template = get_plain_call_template


# numba's own option for a function without NRT (where this numba has it)
_NO_REFERENCE_COUNTS = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
scalar = _njit(error_model="numpy", nogil=True, **_NO_REFERENCE_COUNTS)
allocating_scalar = _njit(error_model="numpy", nogil=True)
# `scalar` inlined at numba-IR level, for small hot helpers whose body should become
# part of the caller's loop (a kernel's, which keeps NRT: there numba's refcount
# pruning drops the inlined helper's counts as well).
inline_scalar = _njit(error_model="numpy", nogil=True, inline="always")
kernel = _njit(error_model="numpy", parallel=True, nogil=True)


class _CompileClock(event.Listener):
    """The seconds numba has spent compiling in this process: the outermost of its
    "numba:compile" events, which a function loaded from the cache does not raise."""
    def __init__(self):
        self.seconds = 0.0
        self.depth = 0
        self.started = 0.0
        self.on_first = None  # called as the next outermost compilation starts

    def on_start(self, ev):
        self.depth += 1  # (first: numba ends the event even if notify raises)
        if self.depth == 1:
            self.started = time.perf_counter()
            if self.on_first is not None:
                notify, self.on_first = self.on_first, None
                notify()

    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            self.seconds += time.perf_counter() - self.started


_clock = _CompileClock()
event.register("numba:compile", _clock)


def compile_seconds() -> float:
    """Seconds spent compiling kernels so far in this process (0 while every kernel
    comes from numba's cache)."""
    return _clock.seconds


@contextmanager
def noticing_compiles(notify):
    """Within the block, call notify() once, as the first compilation starts (a first
    render waits a minute or more for the kernels: the user should know why)."""
    _clock.on_first = notify
    try:
        yield
    finally:
        _clock.on_first = None


def set_threads(n: int) -> None:
    """Run kernels on at most n threads (no more than numba started with). Here, so that
    the command line needs no numba of its own: a file that imports numba is part of
    every kernel's cache stamp (warm_start.KERNEL_SOURCES), and an edit of it would
    compile them all again."""
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def threads() -> int:
    """The number of threads kernels run on."""
    return numba.get_num_threads()


def stack_array(nbty, n):
    """A function that returns an array of n uninitialised entries of type nbty. With
    the JIT they live in the caller's stack frame (the intrinsic puts an alloca in its
    entry block): a traversal stack without malloc, and an array with no reference
    count (no NRT meminfo), which a `scalar` may make. Without the JIT, np.empty."""
    if numba.config.DISABLE_JIT:
        dtype = np.dtype(str(nbty))
        return lambda: np.empty(n, dtype)
    array_type = numba.types.Array(nbty, 1, "C")

    @intrinsic
    def new_stack(typingctx):
        def codegen(context, builder, signature, args):
            elt = context.get_value_type(nbty)
            # in the entry block and not zero-filled (cgutils.alloca_once would clear
            # it on every call): the traversal writes before it reads
            with builder.goto_entry_block():
                ptr = builder.alloca(ir.ArrayType(elt, n))
            i64 = ir.IntType(64)
            size = context.get_abi_sizeof(elt)
            stack = context.make_array(array_type)(context, builder)
            populate_array(stack, data=builder.bitcast(ptr, elt.as_pointer()),
                           shape=[ir.Constant(i64, n)], strides=[ir.Constant(i64, size)],
                           itemsize=ir.Constant(i64, size), meminfo=None)
            return stack._getvalue()
        return array_type(), codegen
    return new_stack
