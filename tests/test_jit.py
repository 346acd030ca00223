"""rtpy.jit: kernels cached on disk load in a new process without numba's registry refresh,
compute what they computed when compiled, and a new signature still compiles after that."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path


from rtpy import jit

ROOT = Path(__file__).resolve().parents[1]

MODULE = textwrap.dedent("""\
    import numpy as np
    from numba import prange

    from rtpy.jit import kernel, scalar


    @scalar
    def twice(x):
        return 2 * x


    @scalar
    def thrice(x):  # its cache is disabled before its first call
        return 3 * x


    @kernel
    def squares_doubled(n):
        out = np.empty(n)          # allocated through numba's runtime (NRT)
        for i in prange(n):
            out[i] = twice(i * i)
        return out
    """)

# One process of a user's run: call the kernel, report whether numba's registries were
# installed by then, then call the helper with the argument type named on the command
# line (the warm run names one that the cold run did not compile, so no cache holds it).
SCRIPT = textwrap.dedent("""\
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from numba.core.registry import cpu_target
    import cached_kernels as m
    cache_path = m.squares_doubled.stats.cache_path  # before the cache is opened
    m.thrice._cache.disable()
    values = m.squares_doubled(5).tolist()
    refreshed = len(cpu_target.target_context._registries) > 0
    m.thrice(2.0)
    print(json.dumps({
        "values": values,
        "refreshed_before_compiling": refreshed,
        "hits": sum(m.squares_doubled.stats.cache_hits.values()),
        "cache_path": cache_path,
        "disabled_hits": sum(m.thrice.stats.cache_hits.values()),
        "twice": m.twice({"int": int, "float": float}[sys.argv[2]](1.25)),
        "refreshed_after_compiling": len(cpu_target.target_context._registries) > 0,
    }))
    """)


def _run(folder: Path, cache: Path, signature_type: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(folder), signature_type], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_this_numba_has_the_cache_internals_the_warm_start_uses():
    # without them rtpy still runs (plain numba caching), 0.13 s slower per start: a new
    # numba that moved them should be noticed, not silently accepted
    assert jit._WARM_START


def test_a_cached_kernel_loads_without_the_registry_refresh_and_computes_the_same(tmp_path):
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    cold = _run(tmp_path, tmp_path / "cache", "int")
    warm = _run(tmp_path, tmp_path / "cache", "float")
    expected = [2.0 * i * i for i in range(5)]
    assert cold["values"] == warm["values"] == expected
    assert cold["hits"] == 0 and cold["refreshed_before_compiling"]
    assert warm["hits"] == 1 and not warm["refreshed_before_compiling"]
    assert cold["twice"] == 2 and warm["twice"] == 2.5 and warm["refreshed_after_compiling"]
    # opened late, the cache still says where it is, and a disabled one neither saves nor loads
    assert Path(warm["cache_path"]).is_relative_to(tmp_path / "cache")
    assert cold["disabled_hits"] == warm["disabled_hits"] == 0


def test_without_the_jit_the_decorators_return_the_plain_function():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    code = ("import rtpy.jit as j\n"
            "def f(x):\n    return x\n"
            "assert j.scalar(f) is f and j.kernel(f) is f and j.inline_scalar(f) is f\n")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
