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
