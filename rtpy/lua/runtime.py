"""Run a scene script in a sandboxed Lua 5.4 (lupa) and collect its render jobs.

The script sees only the environment prelude.lua builds. Every gr call goes
through a Lua wrapper that turns a failed check into `error(message, level)` so
that Lua itself prefixes the script's file and line.
"""
import os
import signal
import sys
import threading
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import lupa.lua54 as lupa

from ..compile.flatten import GraphError
from ..scene.job import RenderJob
from .api import GrApi
from .args import ArgError
from .era import EraDetector
from .sandbox import Sandbox


class SceneError(Exception):
    """A scene that cannot be run; the message is one line naming file and line (every
    character that would break or hide it shown as an escape: `one_line`)."""
    def __init__(self, message: str):
        super().__init__(one_line(message))


def one_line(text: str) -> str:
    """`text` with its unprintable characters as Python writes them in a string's repr
    (a newline as \\n, U+2028 as \\u2028), so that a name or a path holding one can
    neither end the message early nor hide part of it. A space stays a space."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _deny_attributes(obj, name, is_setting):
    raise AttributeError("Python attributes are not visible to scenes")


def load_scene(path: str | Path, era: str | None = None, echo=print) -> list[RenderJob]:
    """Run the scene file and return one RenderJob per gr.render call."""
    path = Path(path)
    if not path.is_file():
        why = ("a folder, not a scene file" if path.is_dir() else
               "not a file that can be read as a scene" if path.exists() else "scene file not found")
        raise SceneError(f"{path}: {why}")
    sandbox = Sandbox(path)
    api = GrApi(sandbox, EraDetector(), era)
    lua = lupa.LuaRuntime(unpack_returned_tuples=True, register_eval=False,
                          register_builtins=False, attribute_filter=_deny_attributes)
    where: list[str] = []  # the scene line of an error raised by Python code
    chunks = [str(path)]  # the scene and its modules, to undo Lua's cut of long names
    host = _host(lua, api, sandbox, echo, where, chunks)
    prelude = resources.files("rtpy.lua").joinpath("prelude.lua").read_text()
    run = lua.execute(prelude, host)
    try:
        run(_source(path), "@" + str(path))
    except lupa.LuaError as e:
        raise SceneError(_full_names(_first_line(e), chunks)) from None
    except Exception as e:  # e.g. the attribute filter, or calling a Python object
        at = where[-1] if where else str(path)
        said = str(e) or type(e).__name__
        if isinstance(e, MemoryError):  # (numpy's says how much it tried; Python's nothing)
            said = f"out of memory ({e})" if str(e) else "out of memory"
        elif isinstance(e, UnicodeDecodeError):  # a string handed to Python, not UTF-8 text
            said = (f"a string is not UTF-8 text (byte {e.object[e.start:e.start + 1]!r} at "
                    f"{e.start}); rtpy reads scene strings as UTF-8")
        raise SceneError(f"{at}: {said}") from e
    if not api.jobs:
        raise SceneError(f"{path}: the scene never calls gr.render, so there is nothing to render")
    return api.jobs


@contextmanager
def stop_if_ctrl_c_is_stuck(grace: float = 1.0):
    """Lua never looks at signals, and a scene that loops without calling Python (or
    catches every KeyboardInterrupt with pcall) never lets Python deliver a Ctrl-C.
    Inside this block a Ctrl-C that has not ended it after `grace` seconds ends the
    process: "rtpy: interrupted", status 130, as the command line says it otherwise.
    A thread waits on Python's wakeup fd, which the signal writes to at once (lupa
    lets other threads run while Lua does). For the command line, around the scene's
    run, which writes no file; in the main thread only (elsewhere it does nothing).
    A count hook in Lua would do it from inside, but made the scene load 1.6 times slower
    (macho-cows' scene: 127 ms → 202)."""
    if threading.current_thread() is not threading.main_thread() or sys.platform == "win32":
        yield  # (Windows: set_wakeup_fd takes sockets only)
        return
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    previous = signal.set_wakeup_fd(write_end)
    done = threading.Event()

    def watch():
        while not done.is_set():
            if signal.SIGINT in os.read(read_end, 64) and not done.wait(grace):
                print("rtpy: interrupted", file=sys.stderr, flush=True)
                os._exit(130)

    watcher = threading.Thread(target=watch, name="rtpy-ctrl-c", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        signal.set_wakeup_fd(previous)
        os.write(write_end, b"\0")  # (wakes the watcher's read: it sees done and ends)
        watcher.join()
        os.close(read_end)
        os.close(write_end)


def _host(lua, api: GrApi, sandbox: Sandbox, echo, where: list, chunks: list):
    """The table of Python callbacks the prelude may use, and nothing else. What they
    say goes back to Lua as one line (`one_line`): lupa would split a message at a
    newline, or at U+2028, on its way out again."""
    def call_gr(name, where, *args):
        try:
            kind, obj = getattr(api, name)(where, *args)
        except (ArgError, PermissionError, GraphError) as e:
            return False, one_line(f"gr.{name}: {e}"), None
        return True, kind, obj

    def call_method(kind, name, obj, *args):
        try:
            result = getattr(api, f"{kind}_{name}")(obj, *args)
        except (ArgError, PermissionError, GraphError) as e:
            named = f" {obj.name!r}" if hasattr(obj, "name") else ""  # (materials have none)
            return False, one_line(f"{kind}{named}:{name}: {e}"), None
        return (True,) + (result or (None, None))

    def read_lines(name, mode, where):
        if not isinstance(name, str):
            return None, "io.open: the file name must be a string"
        if mode not in (None, "r", "rb"):
            return None, f"io.open: scenes may only read files, not open them with mode {mode!r}"
        try:
            path = sandbox.resolve(name)
            text = path.read_text(encoding="utf-8", errors="replace")
        except PermissionError as e:
            return None, one_line(str(e))
        except IsADirectoryError:
            return None, one_line(f"{name}: a folder, not a file (tried {path})")
        except OSError:
            return None, one_line(f"{name}: no such file beside the scene (tried {path})")
        return lua.table_from(text.splitlines()), None

    def read_module(name):
        filename = name.replace(".", "/") + ".lua"
        try:
            path = sandbox.resolve(filename)
        except PermissionError as e:
            return None, one_line(f"require({name!r}): {e}")
        if not path.is_file():
            return None, one_line(f"require({name!r}): module not found (tried {path})")
        chunks.append(sandbox.display(path))
        return _source(path), "@" + sandbox.display(path)

    def echo_lua(*values):
        echo("\t".join(_lua_str(v) for v in values))

    return lua.table_from({
        "gr_names": lua.table_from(GrApi.FUNCTIONS),
        "method_names": lua.table_from({k: lua.table_from(v) for k, v in GrApi.METHODS.items()}),
        "call_gr": call_gr, "call_method": call_method, "read_lines": read_lines,
        "read_module": read_module, "evidence": api.era.add, "print": echo_lua,
        "note_where": lambda at: where.append(at) if at else None,
        "is_exception": lambda value: isinstance(value, BaseException),
    })


def _source(path: Path) -> str:
    """The script's text; a byte-order mark is dropped and a leading '#' line blanked,
    as Lua's own loader does."""
    text = path.read_text(encoding="utf-8", errors="replace").removeprefix("\ufeff")
    if text.startswith("#"):
        text = "--" + text  # keeps the line numbers
    return text


def _first_line(error: Exception) -> str:
    """The message of a Lua error without its traceback, up to its first newline (a
    scene's error('two\\nlines') shows its first; names come escaped already)."""
    message = str(error).split("\nstack traceback:")[0].strip()
    return message.split("\n")[0] if message else "unknown Lua error"


LUA_ID_TAIL = 56  # Lua 5.4 shows a file name longer than 59 as "..." + its last 56


def _full_names(message: str, chunks: list[str]) -> str:
    """Put back the file name Lua shortened at the start of a message."""
    if message.startswith("..."):
        for name in chunks:
            tail = name[-LUA_ID_TAIL:]
            if len(name) > LUA_ID_TAIL and message.startswith("..." + tail + ":"):
                return name + message[3 + len(tail):]
    return message


def _lua_str(value) -> str:
    if value is None:
        return "nil"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer():
        return f"{value:.1f}"
    return str(value)
