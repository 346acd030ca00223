"""rtpy.warm_start: kernels cached on disk load in a new process without numba's registry
refresh, NRT's module from cached machine code, and their bitcode unparsed until linked;
they compute what they computed when compiled, and a new signature still compiles after."""
import json
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path


from rtpy import warm_start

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
    import llvmlite.binding as ll
    from numba.core import event
    hooks = list(ll.ffi.lib._lock._cblist)  # numba's timing of llvmlite calls
    with event.install_recorder("numba:llvm_lock") as llvm_calls:
        values = m.squares_doubled(5).tolist()
    assert ll.ffi.lib._lock._cblist == hooks != []  # off during the load, then back
    refreshed = len(cpu_target.target_context._registries) > 0
    m.thrice(2.0)
    print(json.dumps({
        "values": values,
        "refreshed_before_compiling": refreshed,
        "llvm_call_events": len(llvm_calls.buffer),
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
    assert warm_start.WARM_START


def test_a_cached_kernel_loads_without_the_registry_refresh_and_computes_the_same(tmp_path):
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    cold = _run(tmp_path, tmp_path / "cache", "int")
    warm = _run(tmp_path, tmp_path / "cache", "float")
    expected = [2.0 * i * i for i in range(5)]
    assert cold["values"] == warm["values"] == expected
    assert cold["hits"] == 0 and cold["refreshed_before_compiling"]
    assert warm["hits"] == 1 and not warm["refreshed_before_compiling"]
    # a load's llvmlite calls are not timed (a compilation's are)
    assert cold["llvm_call_events"] > 1000 and warm["llvm_call_events"] == 0
    assert cold["twice"] == 2 and warm["twice"] == 2.5 and warm["refreshed_after_compiling"]
    # opened late, the cache still says where it is, and a disabled one neither saves nor loads
    assert Path(warm["cache_path"]).is_relative_to(tmp_path / "cache")
    assert cold["disabled_hits"] == warm["disabled_hits"] == 0


NRT_SCRIPT = textwrap.dedent("""\
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from numba.core.runtime import nrtdynmod, rtsys
    if sys.argv[2] == "warm":  # NRT's module must come from the cache, not be compiled
        def refuse(ctx):
            raise AssertionError("NRT compiled although its machine code was cached")
        nrtdynmod.compile_nrt_functions = refuse
    import numba, numpy as np
    import cached_kernels as m
    values = m.squares_doubled(5).tolist()
    total = 0.0
    for n in range(1, 50):  # arrays made and dropped: every reference count must balance
        total += m.squares_doubled(n)[-1]

    @numba.njit  # compiled after NRT's module was loaded, and linked with it
    def fresh(n):
        parts = [np.arange(k) for k in range(n)]  # a list of arrays, refcounted
        total = 0
        for part in parts:
            total += part.sum()
        return total
    total += fresh(10)
    stats = rtsys.get_allocation_stats()
    print(json.dumps({"values": values, "total": total,
                      "unfreed": stats.alloc - stats.free, "mi_unfreed": stats.mi_alloc - stats.mi_free}))
    """)


def test_nrt_machine_code_is_cached_and_counts_references_as_the_compiled_one(tmp_path):
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT),
               NUMBA_NRT_STATS="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    runs = {}
    for run in ("cold", "warm"):
        done = subprocess.run([sys.executable, "-c", NRT_SCRIPT, str(tmp_path), run], env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        runs[run] = json.loads(done.stdout.splitlines()[-1])
        if run == "cold":  # written by the first process, beside rtpy's own cache
            assert len(list((tmp_path / "cache").rglob("warm_start.nrt-*.nbo"))) == 1
    expected = (sum(2.0 * (n - 1) ** 2 for n in range(1, 50))
                + sum(j for k in range(10) for j in range(k)))  # fresh(10)
    for got in runs.values():
        assert got["values"] == [2.0 * i * i for i in range(5)] and got["total"] == expected
        assert got["unfreed"] == 0 and got["mi_unfreed"] == 0


def _nrt_run(tmp_path, run, **extra_env):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT),
               NUMBA_NRT_STATS="1", **extra_env)
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", NRT_SCRIPT, str(tmp_path), run], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.splitlines()[-1])
    assert got["values"] == [2.0 * i * i for i in range(5)] and got["unfreed"] == 0
    return got


def _truncate_machine_code(data: bytes) -> bytes:
    # the file: SHA-256 of the payload, then the pickled (name, "object", (object code,
    # bitcode)); a payload that still unpickles, with half its object code, which LLVM
    # would abort the process on, behind the digest of the intact one
    name, kind, (code, bitcode) = pickle.loads(data[32:])
    return data[:32] + pickle.dumps((name, kind, (code[:len(code) // 2], bitcode)))


def test_a_broken_nrt_cache_file_is_compiled_again_and_then_loaded(tmp_path):
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    _nrt_run(tmp_path, "cold")
    (path,) = (tmp_path / "cache").rglob("warm_start.nrt-*.nbo")
    good = path.read_bytes()
    for damage in (b"", b"not a pickle", good[:100], _truncate_machine_code(good)):
        path.write_bytes(damage)
        _nrt_run(tmp_path, "cold")  # compiles NRT (a damaged file must not reach LLVM) ...
        assert path.read_bytes() == good  # ... and writes it whole again
        _nrt_run(tmp_path, "warm")  # which the next process loads
    assert not list((tmp_path / "cache").rglob("*.part"))


def test_with_nrt_debugging_numba_compiles_its_own_module(tmp_path):
    # NUMBA_DEBUG_NRT builds NRT with a trace of every reference count: never cached
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    _nrt_run(tmp_path, "cold", NUMBA_DEBUG_NRT="1")
    assert not list((tmp_path / "cache").rglob("warm_start.nrt-*.nbo"))


LAZY_SCRIPT = textwrap.dedent("""\
    import json, sys
    sys.path.insert(0, sys.argv[1])
    import llvmlite.binding as ll
    import numba
    from numba.core.registry import cpu_target
    from rtpy import warm_start as ws
    parsed = []
    parse_bitcode = ll.parse_bitcode
    ll.parse_bitcode = lambda data, *a: parsed.append(len(data)) or parse_bitcode(data, *a)
    read = []  # the names read from each machine code's symbol table
    elf_defined_symbols = ws._elf_defined_symbols
    ws._elf_defined_symbols = lambda code: read.append(elf_defined_symbols(code)) or read[-1]
    import cached_kernels as m
    values = m.squares_doubled(5).tolist()
    loaded = sum(m.squares_doubled.stats.cache_hits.values()) > 0
    loaded_without_bitcode = loaded and not parsed
    library = next(iter(m.squares_doubled.overloads.values())).library
    names = defined = None
    if loaded_without_bitcode:
        names = read[-1]  # (the kernel's, loaded after NRT's)
        module = library._get_module_for_linking()  # parsed now, when asked for
        defined = {g.name for gs in (module.functions, module.global_variables) for g in gs
                   if not g.is_declaration and g.linkage != ll.Linkage.private}
    with ws._loading_lazily(cpu_target.target_context.codegen()):  # nested: outer's stays
        with ws._loading_lazily(cpu_target.target_context.codegen()):
            pass
        nested_kept = "unserialize_library" in vars(cpu_target.target_context.codegen())
    shadow_left = "unserialize_library" in vars(cpu_target.target_context.codegen())

    @numba.njit  # links the cached `twice` into a new compilation
    def uses(n):
        return m.twice(n) + 1
    print(json.dumps({"values": values, "loaded": loaded,
                      "loaded_without_bitcode": loaded_without_bitcode,
                      "same_names": names is not None and names == defined and len(names) > 3,
                      "uses": uses(3), "hits": sum(m.twice.stats.cache_hits.values()),
                      "nested_kept": nested_kept, "shadow_left": shadow_left}))
    """)


def test_a_cached_kernel_loads_without_its_bitcode_and_links_it_when_asked(tmp_path):
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    env.pop("NUMBA_DISABLE_JIT", None)
    runs = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", LAZY_SCRIPT, str(tmp_path)], env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        runs.append(json.loads(done.stdout.splitlines()[-1]))
    cold, warm = runs
    assert cold["values"] == warm["values"] == [2.0 * i * i for i in range(5)]
    assert warm["loaded_without_bitcode"] and not cold["loaded"]
    # the machine code's symbol table names what the bitcode defines (but private globals)
    assert warm["same_names"]
    assert warm["nested_kept"] and not warm["shadow_left"]  # numba's own way back after it
    assert warm["uses"] == 7 and warm["hits"] >= 1  # a loaded library linked, bitcode parsed


STAMP_SCRIPT = textwrap.dedent("""\
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from rtpy import warm_start
    if sys.argv[2] == "edited":  # as if a module of rtpy with numba code had changed
        warm_start.KERNEL_SOURCES = "edited"
    import cached_kernels as m
    m.squares_doubled(3)
    print(json.dumps({"hits": sum(m.squares_doubled.stats.cache_hits.values())}))
    """)


def test_an_edit_of_any_module_with_numba_code_makes_every_cached_kernel_compile_again(tmp_path):
    # numba checks a cache against its function's own file only; a kernel that inlines
    # a helper of another module (`bvh.mesh_closest` in the renderer) must not load the
    # machine code of the helper as it was before an edit
    names = {name for name, _ in warm_start._numba_sources()}
    assert {"bvh.py", "render/intersect.py", "shapes/triangle.py", "jit.py"} <= names
    # kernels read the primitive kinds of scene/nodes.py and the texture kinds of
    # scene/textures.py as constants
    assert {"scene/nodes.py", "scene/textures.py"} <= names
    # no numba code there, and none that a kernel reads (__init__.py's docstring says
    # "import numba", which is not an import)
    assert not names & {"lua/api.py", "cli.py", "__init__.py", "compile/world.py"}
    (tmp_path / "cached_kernels.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    env.pop("NUMBA_DISABLE_JIT", None)
    hits = []
    for run in ("cold", "warm", "edited", "warm"):
        done = subprocess.run([sys.executable, "-c", STAMP_SCRIPT, str(tmp_path), run], env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        hits.append(json.loads(done.stdout.splitlines()[-1])["hits"])
    assert hits == [0, 1, 0, 0]  # the edit's compilation stamped the cache as edited
