"""How rtpy's kernels load from numba's on-disk cache in a new process, faster than
numba loads them (docs/architecture.md, "What a render costs before the first ray").

`WarmStartCache` is the cache `rtpy.jit`'s decorators give every dispatcher. A load
skips numba's registry refresh (`WarmStartCache`), takes NRT's own module from cached
machine code (`initialize_runtime`), leaves the kernel's bitcode unparsed until it is
linked (`_unserialize_lazily`), and goes unobserved by numba's compile timers
(`_untimed_llvm_calls`). All of it rests on numba internals; each piece checks for
what it uses and otherwise does what numba does.
"""
import contextlib
import hashlib
import os
import pickle
import re
import struct
import sys
import tempfile

import numba

try:  # numba internals; without them kernels cache the ordinary way
    import llvmlite
    import llvmlite.binding as ll
    from numba.core import config
    from numba.core.caching import FunctionCache
    from numba.core.codegen import CPUCodeLibrary, Codegen
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import _nrt_python, nrtdynmod
    from numba.core.runtime.nrt import rtsys
    WARM_START = all(hasattr(FunctionCache, name) for name in
                      ("_load_overload", "_guard_against_spurious_io_errors")) \
        and hasattr(rtsys, "_init")
    _NRT_CACHE = hasattr(rtsys, "_init") and hasattr(type(rtsys), "library") \
        and hasattr(_nrt_python, "c_helpers") and hasattr(nrtdynmod, "create_nrt_module") \
        and hasattr(config, "NRT_STATS") and hasattr(Codegen, "unserialize_library") \
        and all(hasattr(CPUCodeLibrary, name) for name in
                ("enable_object_caching", "serialize_using_object_code"))
    _LAZY_BITCODE = all(hasattr(CPUCodeLibrary, name) for name in
                        ("enable_object_caching", "_set_compiled_object",
                         "_finalize_final_module", "_get_module_for_linking"))
except ImportError:  # pragma: no cover
    WARM_START = _NRT_CACHE = _LAZY_BITCODE = False

    def global_compiler_lock(function):  # (nothing below is called without the internals)
        return function


def _elf_defined_symbols(code: bytes):
    """The names an ELF-64 little-endian object file defines (its symbol table's entries
    with a section, other than section and file names and AArch64's `$x`/`$d` mapping
    symbols), or None for any other format or anything unexpected in it."""
    if code[:4] != b"\x7fELF" or code[4] != 2 or code[5] != 1:
        return None
    try:
        offset, = struct.unpack_from("<Q", code, 0x28)
        entry_size, count = struct.unpack_from("<HH", code, 0x3A)
        sections = [struct.unpack_from("<IIQQQQIIQQ", code, offset + i * entry_size)
                    for i in range(count)]  # (count 0: 65 280 sections or more, not read)
        names = set()
        for _, kind, _, _, start, size, link, _, _, _ in sections:
            if kind != 2:  # SHT_SYMTAB
                continue
            strings = sections[link][4]
            for name, info, _, section, _, _ in struct.iter_unpack("<IBBHQQ",
                                                                  code[start:start + size]):
                if name and section and info & 0xF not in (3, 4):  # not STT_SECTION/FILE
                    end = code.index(b"\0", strings + name)
                    symbol = code[strings + name:end].decode()
                    if not symbol.startswith("$"):
                        names.add(symbol)
    except (struct.error, IndexError, ValueError, UnicodeDecodeError):
        return None
    return names or None


def _loads_lazily(codegen) -> bool:
    """Does this numba have what `_unserialize_lazily` relies on?"""
    return _LAZY_BITCODE and isinstance(getattr(getattr(codegen, "_engine", None),
                                                "_defined_symbols", None), set)


def _unserialize_lazily(codegen, state):
    """numba's `CPUCodeLibrary._unserialize` of cached machine code, without parsing the
    library's bitcode: 60 ms of a small render's 80 ms of kernel loads. numba parses it
    for two things. One is linking the library into a later compilation, which a kernel
    called from Python never is; it is parsed then, if ever. The other is the list of
    names the library defines, which the machine code's own symbol table gives (the same
    names but LLVM's private globals, such as switch tables, which are never looked up;
    checked by tests/test_jit.py). None where it cannot be done so: numba's way."""
    name, kind, data = state
    if kind != "object" or not _loads_lazily(codegen):
        return None
    machine_code, bitcode = data
    names = _elf_defined_symbols(machine_code)
    if names is None:
        return None
    library = codegen.create_library(name)
    library.enable_object_caching()
    library._set_compiled_object(machine_code)
    unparsed = [bitcode]

    def module_for_linking():
        if library._shared_module is None:
            library._shared_module = ll.parse_bitcode(unparsed.pop())
        return library._shared_module
    library._get_module_for_linking = module_for_linking
    library._finalize_final_module()
    codegen._engine._defined_symbols |= names
    return library


@contextlib.contextmanager
def _loading_lazily(codegen):
    """While a cached kernel loads, numba's `codegen.unserialize_library` is
    `_unserialize_lazily` (a load within a load leaves the outer one's in place)."""
    if not _loads_lazily(codegen) or "unserialize_library" in vars(codegen):
        yield
        return
    numba_way = codegen.unserialize_library
    codegen.unserialize_library = lambda state: (_unserialize_lazily(codegen, state)
                                                 or numba_way(state))
    try:
        yield
    finally:
        del codegen.unserialize_library


def _nrt_anchor():
    """Names the cache folder of NRT's machine code: numba's folder for this module."""


def _nrt_cache_file(codegen) -> str:
    """Where NRT's machine code for this numba, llvmlite, Python and CPU is kept."""
    key = repr((1, numba.__version__, llvmlite.__version__, sys.version_info[:2],
                codegen.magic_tuple()))
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return os.path.join(FunctionCache(_nrt_anchor)._cache_path,
                        f"warm_start.nrt-{digest}.nbo")


def _compile_nrt(target_context):
    """numba's `nrtdynmod.compile_nrt_functions`, keeping the machine code (a library
    caches its object code only when asked to before it is finalised)."""
    ir_module, library = nrtdynmod.create_nrt_module(target_context)
    library.enable_object_caching()
    library.add_ir_module(ir_module)
    library.finalize()
    return library


def _read_nrt(path, codegen):
    """NRT's library from the file at `path`, or None. The file is a SHA-256 of its
    payload, then the payload: LLVM aborts the process on damaged machine code rather
    than raising, so damage must be caught before the payload reaches it."""
    try:
        with open(path, "rb") as f:
            digest, payload = f.read(32), f.read()
        if hashlib.sha256(payload).digest() != digest:
            return None
        state = pickle.loads(payload)
        return _unserialize_lazily(codegen, state) or codegen.unserialize_library(state)
    except Exception:  # absent, or from another numba: compile it
        return None


def _write_nrt(path, library):
    """Save NRT's machine code at `path`, whole or not at all, whoever writes at once."""
    part = None
    try:
        payload = pickle.dumps(library.serialize_using_object_code())
        fd, part = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".part")
        with os.fdopen(fd, "wb") as f:
            f.write(hashlib.sha256(payload).digest() + payload)
        os.replace(part, path)
    except Exception:  # a read-only or full disk: the next process compiles it again
        if part is not None and os.path.exists(part):
            os.remove(part)


@contextlib.contextmanager
def _untimed_llvm_calls():
    """numba hooks every llvmlite call to time the LLVM work of its compilations: two
    events per call, a few µs each. Loading a cached kernel makes hundreds of calls (740
    for the trace kernel, 3 000 in a small render: 10 ms) and has nothing to time."""
    lock = getattr(getattr(ll.ffi, "lib", None), "_lock", None)
    hooks = getattr(lock, "_cblist", None)
    if not isinstance(hooks, list):  # pragma: no cover  (another llvmlite)
        yield
        return
    lock._cblist = []
    try:
        yield
    finally:
        lock._cblist = hooks


@global_compiler_lock
def initialize_runtime(target_context) -> None:
    """numba's `rtsys.initialize`, with NRT's own LLVM module (its atomic reference counts)
    loaded from machine code cached beside rtpy's kernels instead of compiled in every
    process: 3 ms instead of 18 (docs/architecture.md, "Start-up"). The file is written
    the first time, and anything wrong with it means a compilation, as numba does it.
    With NUMBA_DEBUG_NRT numba builds a different module (it traces every reference
    count), so then numba compiles it as usual and no file is read or written."""
    if rtsys._init:
        return
    if not _NRT_CACHE or getattr(config, "DEBUG_NRT", False) \
            or getattr(nrtdynmod, "_disable_atomicity", 0):
        rtsys.initialize(target_context)
        return
    if config.NRT_STATS:
        _nrt_python.memsys_enable_stats()
    for name, address in _nrt_python.c_helpers.items():  # before the module is linked
        ll.add_symbol(name if name.startswith("_") else "NRT_" + name, address)
    codegen = target_context.codegen()
    try:
        path = _nrt_cache_file(codegen)
    except Exception:  # no writable cache folder: numba's own caching fails the same way
        path = None
    library = None if path is None else _read_nrt(path, codegen)
    compiled = library is None
    if compiled:
        library = _compile_nrt(target_context)
    rtsys._library = library
    rtsys._init = True
    if compiled and path is not None:
        _write_nrt(path, library)


_PACKAGE = os.path.dirname(os.path.abspath(__file__))
# a line that imports numba or rtpy.jit (at any indent; words in a docstring do not
# count), and one that imports from another module of rtpy (`from ..scene.nodes import
# BOX`). Each begins with a newline, which re finds faster than a `^` (the texts are
# read with one in front): the digest takes about 5 ms instead of 10.
_NUMBA_CODE = re.compile(rb"\n[ \t]*(?:import numba|from numba[ .]|from (?:rtpy|\.*)\.?jit import)")
_RTPY_IMPORT = re.compile(rb"\n[ \t]*from (\.+|rtpy\.)([\w.]*) import \(?([\w, ]*)")


def _package_files():
    """{path relative to the package: contents} of every .py file of rtpy."""
    files = {}
    for folder, dirs, names in os.walk(_PACKAGE):
        dirs[:] = sorted(d for d in dirs if not d.startswith((".", "__")))
        for name in names:
            if name.endswith(".py") and not name.startswith("."):
                try:
                    with open(os.path.join(folder, name), "rb") as f:
                        text = b"\n" + f.read()
                except OSError:  # (a file that went away during the walk)
                    continue
                files[os.path.relpath(os.path.join(folder, name), _PACKAGE).replace(os.sep, "/")] = text
    return files


def _imported_files(relative, text, files):
    """The files of rtpy (among `files`) that the module at `relative` imports from."""
    here = relative.split("/")[:-1]
    found = []
    for dots, name, names in _RTPY_IMPORT.findall(text):
        base = here[:len(here) - (len(dots) - 1)] if dots.startswith(b".") else []
        base = base + [p for p in name.decode().split(".") if p]
        # `from . import records`: the modules named; `from .nodes import BOX`: that one
        modules = [base + [n.strip()] for n in names.decode().split(",")] if not name else [base]
        for parts in modules:
            for candidate in ("/".join(parts) + ".py", "/".join(parts + ["__init__.py"])):
                if candidate in files:
                    found.append(candidate)
                    break
    return found


def _numba_sources():
    """(path relative to the package, contents) of each file of rtpy whose contents a
    kernel can see: those that import numba or `rtpy.jit`'s decorators, and the files
    they import from, transitively (a kernel freezes the constants it reads, such as
    scene/nodes.py's primitive kinds, into its machine code)."""
    files = _package_files()
    todo = [relative for relative, text in files.items() if _NUMBA_CODE.search(text)]
    found = set(todo)
    while todo:
        relative = todo.pop()
        for other in _imported_files(relative, files[relative], files):
            if other not in found:
                found.add(other)
                todo.append(other)
    return [(relative, files[relative][1:]) for relative in sorted(found)]


def _kernel_sources():
    """A digest of `_numba_sources`, names and contents.

    numba stamps a function's cache with its own file only, so a kernel that inlines a
    helper from another module (the renderer's walks inline `bvh.mesh_closest`) would
    load stale machine code after an edit of that helper, or of a constant it reads.
    Every cache of rtpy's decorators is stamped with this as well: an edit of any of
    those files recompiles them all, an edit elsewhere (the Lua API, the command line)
    none. Taken when this module is imported, before any kernel is compiled: about
    5 ms."""
    digest = hashlib.sha256()
    for relative, text in _numba_sources():
        digest.update(relative.encode() + b"\0" + text + b"\0")
    return digest.hexdigest()


KERNEL_SOURCES = _kernel_sources()


if WARM_START:
    class WarmStartCache(FunctionCache):
        """numba's on-disk cache of one function, opened when first used, and loading
        without first refreshing numba's registries (docs/architecture.md, "Start-up").

        `FunctionCache.load_overload` begins with `target_context.refresh()`, which
        imports and installs every typing and lowering registry numba has: 0.13 s on
        the first cached kernel of a process, a quarter of a warm render's start-up. A
        cached kernel is machine code that needs none of them, only numba's runtime
        (NRT) for the arrays it allocates, so that alone is initialised here. A
        compilation (a cache miss, a new signature) refreshes the registries itself
        (numba's `CompilerBase`). NRT's own module is cached too (`initialize_runtime`),
        and a load's llvmlite calls go unobserved by numba's compile timers. Opening the
        cache late also skips locating the cache folder (a test file written there) for
        the ~160 functions that a render never calls from Python."""

        def __init__(self, py_func):
            self._py_func = py_func
            self._name = repr(py_func)
            self._enabled = True
            self._opened = False

        def _open(self):
            if not self._opened:
                enabled = self._enabled
                FunctionCache.__init__(self, self._py_func)
                index = getattr(self, "_cache_file", None)
                if hasattr(index, "_source_stamp"):  # (numba's index of the cache)
                    index._source_stamp = (index._source_stamp, KERNEL_SOURCES)
                self._enabled = enabled
                self._opened = True

        def load_overload(self, sig, target_context):
            self._open()
            with _untimed_llvm_calls():  # (NRT's module too: loaded, or compiled once)
                initialize_runtime(target_context)
                with self._guard_against_spurious_io_errors(), \
                        _loading_lazily(target_context.codegen()):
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
