"""rtpy.jit: the decorators every kernel uses."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_without_the_jit_the_decorators_return_the_plain_function():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    code = ("import rtpy.jit as j\n"
            "def f(x):\n    return x\n"
            "assert j.scalar(f) is f and j.kernel(f) is f and j.inline_scalar(f) is f\n")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_without_the_jit_every_module_imports():
    """NUMBA_DISABLE_JIT=1 runs every kernel as plain Python (a debugger can step
    through it): then the decorators hand back plain functions, which have no
    `py_func`, and every module of rtpy must still import."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    code = ("import importlib, pkgutil, rtpy\n"
            "for m in pkgutil.walk_packages(rtpy.__path__, 'rtpy.'):\n"
            "    if not m.name.endswith('__main__'):  # (that one runs the command line)\n"
            "        importlib.import_module(m.name)\n")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr


COUNTING = '''
import numpy as np
from rtpy.jit import allocating_scalar, kernel, scalar, stack_array
import numba

new_scratch = stack_array(numba.types.float64, 8)


@scalar
def helper(a, b, c, i):
    scratch = new_scratch()
    scratch[0] = a[i] + b[i]
    return scratch[0] * c[i]


@allocating_scalar
def making(n):
    return np.arange(n) * 2.0


@kernel
def loop(a, b, c, out):
    for i in numba.prange(a.shape[0]):
        out[i] = helper(a, b, c, i)
'''


def run_with_jit(tmp_path, name, module, code):
    """Run `code` in a fresh Python with the JIT on, numba's cache in tmp_path, and the
    module `name` (its source `module`) importable; returns its stdout, split."""
    path = tmp_path / f"{name}.py"
    if not path.exists():  # (rewritten, it would stamp numba's cache of it stale)
        path.write_text(module)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()

def test_a_scalar_keeps_no_reference_counts_and_an_allocating_one_makes_arrays(tmp_path):
    """A `scalar` call takes no references to its array arguments (two atomic operations
    per array per call otherwise; docs/architecture.md, "Reference counts"), so it
    cannot make an array but from `stack_array`; an `allocating_scalar` can."""
    code = ("import re, numpy as np, counting as c\n"
            "a = np.arange(5.0); out = np.empty(5)\n"
            "c.loop(a, a, a, out)\n"
            "assert (out == 2 * a * a).all(), out\n"
            "assert (c.making(3) == [0.0, 2.0, 4.0]).all()\n"
            "ir = c.helper.inspect_llvm(c.helper.signatures[0])\n"
            "print(len(re.findall(r'call [^\\n]*@NRT_(incref|decref)', ir)))\n"
            "ir = c.making.inspect_llvm(c.making.signatures[0])\n"
            "print(len(re.findall(r'@NRT_MemInfo_alloc', ir)) > 0)\n")
    assert run_with_jit(tmp_path, "counting", COUNTING, code) == ["0", "True"]


CONSTANTS = '''
import numba
from rtpy.jit import kernel, scalar


@scalar
def scaled(x, k, negate):
    return -x * k if negate else x * k


@kernel
def by_variables(a, k, negate, out):
    for i in numba.prange(a.shape[0]):
        out[i] = scaled(a[i], k, negate)


@kernel
def by_constants(a, out):
    for i in numba.prange(a.shape[0]):
        out[i] = scaled(a[i], 2, True) + scaled(a[i], 3, False)
'''


def test_a_scalar_called_with_constants_is_compiled_once_per_argument_types(tmp_path):
    """numba types a constant argument as a literal and would compile the callee once
    more per literal value (the shadow kernel's trace_ray(..., True, ...) beside
    _trace_kernel's trace_ray(..., first_hit, ...)); rtpy's decorators type it plainly."""
    code = ("import numpy as np, constants as c\n"
            "a = np.arange(4.0); out = np.empty(4)\n"
            "c.by_variables(a, 2, True, out)\n"
            "assert (out == -2 * a).all(), out\n"
            "c.by_constants(a, out)\n"
            "assert (out == a).all(), out\n"
            "print(len(c.scaled.signatures), *c.scaled.signatures[0])\n")
    assert run_with_jit(tmp_path, "constants", CONSTANTS, code) == ["1", "float64", "int64",
                                                                    "bool"]


def test_the_compile_clock_counts_compiling_and_not_loading_from_the_cache(tmp_path):
    """`compile_seconds` grows while numba compiles, and `noticing_compiles` tells of it
    once; a second process loads the kernel from numba's cache, and neither happens."""
    code = ("import numpy as np, counting as c\n"
            "from rtpy import jit\n"
            "told = []\n"
            "a = np.arange(5.0); out = np.empty(5)\n"
            "before = jit.compile_seconds()\n"
            "with jit.noticing_compiles(lambda: told.append(1)):\n"
            "    c.loop(a, a, a, out)\n"
            "    c.loop(a, a, a, out)\n"
            "print(before, jit.compile_seconds() > 0.05, len(told))\n")
    assert run_with_jit(tmp_path, "counting", COUNTING, code) == ["0.0", "True", "1"]
    # the same again: numba's cache in tmp_path now holds the kernel
    assert run_with_jit(tmp_path, "counting", COUNTING, code) == ["0.0", "False", "0"]
