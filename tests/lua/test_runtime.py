"""load_scene: running a script, collecting its jobs, and error messages with file and line."""
import signal
import subprocess
import sys
import time

import pytest

from rtpy.lua.runtime import SceneError, load_scene
from rtpy.scene.job import RenderJob

from ..conftest import MODERN, OLD, RENDER, needs_corpus, run_scene, scene_error, write_scene

MODULES = ["buckyball", "cylinder", "dodeca", "mickey", "readobj", "smstdodeca"]  # no gr.render
SCENES = ["hier", "instance", "macho-cows", "nonhier", "simple-cows", "simple"]


def test_one_job_per_render_call(tmp_path):
    jobs, _ = run_scene(tmp_path, RENDER + RENDER)
    assert len(jobs) == 3
    assert all(isinstance(j, RenderJob) for j in jobs)
    assert {j.scene_file for j in jobs} == {str(tmp_path / "scene.lua")}


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "nope.lua")


def test_scene_without_render_is_an_error(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\n", render=False)
    assert message == (f"{tmp_path / 'scene.lua'}: the scene never calls gr.render, "
                       "so there is nothing to render")


def test_print_and_io_write_go_to_echo(tmp_path):
    _, printed = run_scene(tmp_path, "print('a', 1, 2.5, true, nil)\nio.write('w')\nprint(3.0)\n")
    assert printed == ["a\t1\t2.5\ttrue\tnil", "w", "3.0"]


def test_gr_error_names_the_line_of_the_gr_call(tmp_path):
    text = ("local function bad()\n  local s = gr.nh_sphere('s', {0, 0, 0}, -1)\n  return s\nend\n\nbad()\n")
    message = scene_error(tmp_path, text)
    assert message == (f"{tmp_path / 'scene.lua'}:2: gr.nh_sphere: argument 3 (radius) "
                       "must be positive, got -1")


def test_runtime_lua_error_names_the_line(tmp_path):
    message = scene_error(tmp_path, "local t = nil\n\nprint(t.x)\n")
    assert message == f"{tmp_path / 'scene.lua'}:3: attempt to index a nil value (local 't')"


def test_scene_error_call_is_reported(tmp_path):
    message = scene_error(tmp_path, "error('my own mistake')\n")
    assert message == f"{tmp_path / 'scene.lua'}:1: my own mistake"


@pytest.mark.parametrize("value, said", [
    ("{code = 1}", "(error object is a table value)"),
    ("nil", "(error object is a nil value)"),
    ("gr.node('n')._py", "(error object is a userdata value)"),
    ("42", "42"),
    ("setmetatable({}, {__tostring = function() return 'my own mistake' end})",
     "my own mistake"),
])
def test_scene_error_of_a_value_that_is_not_a_string_names_the_line(tmp_path, value, said):
    """Lua adds no position to such a value; it is worded as Lua's own interpreter
    does, after the scene's line (before: 'unknown Lua error', 'stack traceback:')."""
    message = scene_error(tmp_path, f"local x = 1\nerror({value})\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: {said}"


@pytest.mark.parametrize("value, said", [
    ("'bad \\255 byte'", "bad \\xff byte"),  # (an invalid UTF-8 byte, as Python escapes it)
    ("'caf\\195\\169 \\200'", "caf\u00e9 \\xc8"),  # (a valid é kept)
    ("setmetatable({}, {__tostring = function() return 'x\\255' end})", "x\\xff"),
    ("'one\\u{2028}line'", "one\\u2028line"),  # (lupa would split the message there)
    ("'a\\vb\\rc\\29d'", "a\\x0bb\\rc\\x1dd"),  # (and at these, as splitlines does)
])
def test_an_error_that_is_not_utf8_keeps_its_line(tmp_path, value, said):
    """Before, the message itself could not reach Python: 'scene.lua: a string is not
    UTF-8 text', with no line."""
    message = scene_error(tmp_path, f"local x = 1\nerror({value})\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: {said}"


def test_a_syntax_error_at_a_byte_that_is_not_utf8_keeps_its_line(tmp_path):
    message = scene_error(tmp_path, 'local a = 1\nx = "abc\\255\n')
    assert message == f"""{tmp_path / 'scene.lua'}:2: unfinished string near '"abc\\xff'"""


@pytest.mark.parametrize("body, said", [
    ("local f = loadstring('local a = 1\\n gr.sphere(3, 4)')\n\nf()\n",
     "3: [string \"local a = 1...\"]:2: gr.sphere: expects 1 argument (name), got 2"),
    ("local g = load(\"error('inner')\")\npcall(print)\ng()\n",
     "3: [string \"error('inner')\"]:1: inner"),
    ("local n = 0\nlocal f = load(function() n = n + 1; if n == 1 then return 'z = nil + 1' end end)\nf()\n",
     "3: (load):1: attempt to perform arithmetic on a nil value"),
    ("local f = load(\"error('named one')\", '=mine')\n\nf()\n", "3: mine:1: named one"),
])
def test_an_error_in_a_loaded_chunk_names_the_scene_line_that_ran_it(tmp_path, body, said):
    """A chunk of loadstring or load has no file: its own position alone ('[string
    ...]:2:') did not say where in the scene."""
    assert scene_error(tmp_path, body) == f"{tmp_path / 'scene.lua'}:{said}"


@pytest.mark.parametrize("body, said", [
    ("s = gr.sphere('a\\nb')\ns:set_material(3)\n",
     "2: node 'a\\nb':set_material: argument 1 (material) must be a material, got 3"),
    ("s = gr.sphere('s')\ns['x\\ty'](s)\n", "2: node has no method 'x\\ty'"),
    ("s = gr.sphere('s')\ns['x\\u{2028}y'](s)\n", "2: node has no method 'x\\u2028y'"),
    ("s = gr.sphere('a\\\\nb')\ns:set_material(3)\n", "2: node 'a\\\\nb':set_material:"),
    ("require('a\\0b')\n", "1: require('a\\x00b'): 'a\\x00b.lua' holds a NUL character"),
    ("require('a\\nb')\n", "1: require('a\\nb'): module not found (tried "),
    ("x = os['a\\nb']\n", "1: os.a\\nb is not available to scenes"),
])
def test_a_name_with_control_characters_stays_on_one_line(tmp_path, body, said):
    """Before, a newline in a node's name ended the one-line message at 'node 'a', and
    a NUL was printed as it was."""
    message = scene_error(tmp_path, body)
    assert message.startswith(f"{tmp_path / 'scene.lua'}:{said}"), message
    assert message.isprintable(), message


def test_a_module_that_failed_loads_again(tmp_path):
    """Its error caught by pcall, it is not "still loading" (a cycle) the next time."""
    write_scene(tmp_path, "n = (n or 0) + 1\nif n == 1 then error('first time') end\n",
                "flaky.lua")
    _, printed = run_scene(tmp_path, "print(pcall(require, 'flaky'))\nprint(require('flaky'), n)\n")
    assert printed[0].startswith("false\t") and printed[0].endswith("flaky.lua:2: first time")
    assert printed[1] == "true\t2"  # (loaded again, and this time it ran to its end)


def test_modules_that_require_each_other_are_reported(tmp_path):
    write_scene(tmp_path, "require('b')\n", "a.lua")
    write_scene(tmp_path, "require('a')\n", "b.lua")
    message = scene_error(tmp_path, "require('a')\n")
    assert message == (f"{tmp_path / 'b.lua'}:1: require('a'): 'a' is still loading "
                       "(modules that require each other, or a module that requires itself)")


@pytest.mark.parametrize("loop", [
    "for i = 1, 1e12 do end",
    "for i = 1, 1e12 do pcall(gr.node, 'n') end",
    "while true do pcall(function() for i = 1, 1e12 do end end) end",
    "while true do xpcall(function() for i = 1, 1e12 do end end, print) end",
    "coroutine.wrap(function() for i = 1, 1e12 do end end)()",
    "local co = coroutine.create(function() for i = 1, 1e12 do end end)\n"
    "while true do coroutine.resume(co) end",
])
def test_ctrl_c_stops_a_scene_that_loops(tmp_path, loop):
    """A loop that never calls Python (Lua never looks at signals), one in a
    coroutine, or one that catches each KeyboardInterrupt with pcall, still stops at
    Ctrl-C: rtpy says so and exits 130 (`runtime.stop_if_ctrl_c_is_stuck`). Without
    it the first loop runs on for hours."""
    scene = write_scene(tmp_path, f"print('looping')\n{loop}\n" + RENDER)
    cli = subprocess.Popen([sys.executable, "-m", "rtpy", "render", str(scene), "-f",
                            "-o", str(tmp_path / "out.png")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert cli.stdout.readline().strip() == "looping"
        time.sleep(0.2)
        cli.send_signal(signal.SIGINT)
        _, err = cli.communicate(timeout=60)
    finally:
        cli.kill()
    assert cli.returncode == 130 and err.strip() == "rtpy: interrupted", err


def test_scene_may_catch_a_gr_error_with_pcall(tmp_path):
    text = "local ok, e = pcall(gr.nh_sphere, 's', {0, 0, 0}, -1)\nprint(ok, e)\n"
    _, printed = run_scene(tmp_path, text)
    assert printed[0].startswith("false\t")
    assert "gr.nh_sphere: argument 3 (radius) must be positive, got -1" in printed[0]


def test_method_called_with_a_dot_is_explained(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\nn.translate(1, 2, 3)\n")
    assert message == (f"{tmp_path / 'scene.lua'}:2: node:translate must be called with ':' "
                       "(obj:translate(...))")


def test_method_called_with_a_dot_on_another_object_is_explained(tmp_path):
    """m.set_texture(node, t) passes the node as self: refused, not set on the node."""
    message = scene_error(tmp_path, "m = gr.material({1, 1, 1}, {0, 0, 0}, 0)\nn = gr.node('n')\n"
                          "t = gr.checkerboard_texture({1, 1, 1}, {0, 0, 0}, 'l', 1)\n"
                          "m.set_texture(n, t)\n")
    assert message == (f"{tmp_path / 'scene.lua'}:4: material:set_texture must be called with ':' "
                       "(obj:set_texture(...))")


def test_unknown_method_is_named(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\nn:spin(3)\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: node has no method 'spin'"


def test_material_has_no_node_methods(tmp_path):
    message = scene_error(tmp_path, "m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\nm:translate(1, 2, 3)\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: material has no method 'translate'"


def test_cycle_in_the_graph_is_reported_at_render(tmp_path):
    text = ("a = gr.node('a')\nb = gr.node('b')\na:add_child(b)\nb:add_child(a)\n"
            "gr.render(a, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n")
    message = scene_error(tmp_path, text, render=False)
    assert message.startswith(f"{tmp_path / 'scene.lua'}:5: gr.render: node ")
    assert "is its own ancestor (a cycle in add_child)" in message


def test_a_node_under_itself_is_the_node_named(tmp_path):
    text = ("root = gr.node('root')\nroot:add_child(gr.nh_sphere('s', {0, 0, 0}, 1))\n"
            "root:add_child(root)\n"
            "gr.render(root, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n")
    message = scene_error(tmp_path, text, render=False)
    assert message == (f"{tmp_path / 'scene.lua'}:4: gr.render: node 'root' is its own "
                       "ancestor (a cycle in add_child)")


def test_a_deep_chain_of_nodes_is_not_a_cycle(tmp_path):
    """Cycles are found on the path from the root, not by depth: 300 levels render (the
    walk stops at MAX_DEPTH, 400, with a message of its own)."""
    chain = ("local n = gr.node('n0')\nroot = n\nfor i = 1, {} do local c = gr.node('n' .. i);"
             " n:add_child(c); n = c end\nn:add_child(gr.nh_sphere('s', {{0, 0, 0}}, 1))\n"
             "gr.render(root, 'o.png', 8, 8, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 50, {{0, 0, 0}}, {{}})\n")
    jobs, _ = run_scene(tmp_path, chain.format(300), render=False)
    assert len(jobs) == 1
    message = scene_error(tmp_path, chain.format(500), render=False)
    assert message.endswith("gr.render: node 'n400' is 400 levels below the root; "
                            "rtpy walks at most 400")


def test_syntax_error_in_a_module_names_the_module(tmp_path):
    write_scene(tmp_path, "x = 1\ny = = 2\n", "broken.lua")
    message = scene_error(tmp_path, "require('broken')\n")
    assert message == f"{tmp_path / 'broken.lua'}:2: unexpected symbol near '='"


def test_gr_error_in_a_module_names_the_module_line(tmp_path):
    write_scene(tmp_path, "\n\nm = gr.mesh('m', 'missing.obj')\n", "meshes.lua")
    message = scene_error(tmp_path, "require('meshes')\n")
    assert message.startswith(f"{tmp_path / 'meshes.lua'}:3: gr.mesh: argument 2: OBJ file not found")


def test_relative_scene_path_is_kept_relative(tmp_path, monkeypatch):
    write_scene(tmp_path, "x = = 1\n", "sub/rel.lua")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError) as info:
        load_scene("sub/rel.lua")
    assert str(info.value) == "sub/rel.lua:1: unexpected symbol near '='"


def test_long_file_names_are_not_cut_short(tmp_path):
    """Lua shortens chunk names over 59 characters to '...tail'; messages show them whole."""
    folder = tmp_path / ("a_rather_long_folder_name_" * 4)
    write_scene(folder, "\nn = = 1\n", "long_module_name.lua")
    scene = folder / "long_scene_name.lua"
    assert len(str(scene)) > 100
    for text, where in [("\n\nx = = 1\n", scene), ("s = gr.sphere()\n", scene),
                        ("require('long_module_name')\n", folder / "long_module_name.lua")]:
        message = scene_error(folder, text, name="long_scene_name.lua")
        assert message.startswith(f"{where}:"), message
        assert "..." not in message


def test_era_reason_names_the_full_path(tmp_path):
    folder = tmp_path / ("long_folder_" * 8)
    jobs, _ = run_scene(folder, "local a = unpack({1})\n")
    assert jobs[0].era_reason == f"unpack() at {folder / 'scene.lua'}:1"


@needs_corpus
@pytest.mark.parametrize("path", [OLD / f"{n}.lua" for n in SCENES] +
                         [MODERN / f"{n}.lua" for n in SCENES + ["nonhier2"]],
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_corpus_scene_loads_with_one_job(path):
    (job,) = load_scene(path, echo=lambda *a: None)
    assert job.width == job.height == 256
    assert job.instances and job.lights
    assert job.output.endswith(".png")


@needs_corpus
@pytest.mark.parametrize("name", MODULES)
def test_corpus_module_alone_has_nothing_to_render(name):
    with pytest.raises(SceneError) as info:
        load_scene(OLD / f"{name}.lua", echo=lambda *a: None)
    assert str(info.value) == (f"{OLD / name}.lua: the scene never calls gr.render, "
                               "so there is nothing to render")
