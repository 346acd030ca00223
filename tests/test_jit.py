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
