"""Shared fixtures: the course corpus, scene files in tmp_path, the CLI in-process."""
import contextlib
import io
import os
import traceback
from pathlib import Path

import pytest
from hypothesis import settings

# CI replays the same hypothesis examples every run (derandomize), so a landing
# never depends on luck; developers' runs explore new examples and keep failures
# in the local example database for @example pins.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

CORPUS = (Path(__file__).resolve().parents[1] / ".." / "shared" / "corpus").resolve()
A4 = CORPUS / "a4"
OLD = A4 / "kkevinchou__CS488-A4"    # 2005 framework (Lua 5.0/5.1, M = M·T)
MODERN = A4 / "mismayil__cs488"      # Fall 2015 course files (Lua 5.3, M = T·M)

needs_corpus = pytest.mark.skipif(
    not (OLD.is_dir() and MODERN.is_dir()),
    reason=f"the course corpus is not at {A4} (it lives in ../shared/corpus beside the repo)")

# A minimal render call to append to scripts that only test the Lua layer.
RENDER = ("gr.render(gr.node('root'), 'out.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50,"
          " {0.1, 0.1, 0.1}, {})\n")

# One red sphere, one light: renders in an 8x8 image in well under a second (warm).
SPHERE_SCENE = """\
red = gr.material({1, 0, 0}, {0.5, 0.5, 0.5}, 25)
root = gr.node('root')
s = gr.nh_sphere('s', {0, 0, 0}, 1)
s:set_material(red)
root:add_child(s)
l = gr.light({0, 5, 5}, {1, 1, 1}, {1, 0, 0})
gr.render(root, 'out.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0.1, 0.1, 0.1}, {l})
"""


def write_scene(tmp_path: Path, text: str, name: str = "scene.lua") -> Path:
    """Write a scene (or module, or OBJ) file into tmp_path and return its path."""
    path = Path(tmp_path) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def run_cli(*args) -> tuple[int, str, str]:
    """rtpy.cli.main in-process: (exit status, stdout, stderr).

    An exception that escapes main (only with --debug) is reported the way the
    interpreter would: its traceback on stderr and status 1.
    """
    from rtpy.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as e:  # argparse: usage errors and --help
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except Exception:
            traceback.print_exc(file=err)
            code = 1
    return code, out.getvalue(), err.getvalue()



def run_scene(tmp_path: Path, text: str, name: str = "scene.lua", render: bool = True, **kw):
    """load_scene on `text` (+ a minimal gr.render): (jobs, lines the scene printed)."""
    from rtpy.lua.runtime import load_scene
    printed: list[str] = []
    path = write_scene(tmp_path, text + (RENDER if render else ""), name)
    return load_scene(path, echo=printed.append, **kw), printed


def scene_error(tmp_path: Path, text: str, name: str = "scene.lua", render: bool = True, **kw) -> str:
    """The SceneError message load_scene raises for `text` (fails if it raises none)."""
    from rtpy.lua.runtime import SceneError
    with pytest.raises(SceneError) as info:
        run_scene(tmp_path, text, name, render, **kw)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message, message
    return message
