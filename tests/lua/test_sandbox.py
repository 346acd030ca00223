"""The sandbox: a scene may read files beside itself and nothing more (SPEC.md).

Plus the old-Lua names 2005-era scripts need (unpack, table.getn, string.gfind,
require, io.open, a leading '#' line).
"""
import shutil

import pytest

from ..conftest import OLD, needs_corpus, run_scene, scene_error, write_scene


# -- what a scene may not do -----------------------------------------------------------

@pytest.mark.parametrize("call, name, why", [
    ("os.execute('touch pwned')", "os.execute", "a scene cannot run programs or change files"),
    ("os.remove('victim.txt')", "os.remove", "a scene cannot run programs or change files"),
    ("os.rename('victim.txt', 'x')", "os.rename", "a scene cannot run programs or change files"),
    ("os.getenv('HOME')", "os.getenv", "a scene cannot run programs or change files"),
    ("io.popen('ls')", "io.popen", "a scene may only read files beside itself, with io.open"),
    ("io.output('victim.txt')", "io.output", "a scene may only read files beside itself, with io.open"),
    ("dofile('victim.txt')", "dofile", "a scene may only load Lua files beside itself"),
    ("loadfile('victim.txt')", "loadfile", "a scene may only load Lua files beside itself"),
    ("print(debug.getinfo(1))", "debug", "the debug library could reach outside the sandbox"),
    ("print(package.loadlib)", "package", "a scene may only load Lua files beside itself"),
    ("print(python.eval('1'))", "python", "Python objects are not reachable from a scene"),
    ("print(Python)", "Python", "Python objects are not reachable from a scene"),
])
def test_unsafe_library_is_refused_with_a_reason(tmp_path, call, name, why):
    victim = write_scene(tmp_path, "keep me", "victim.txt")
    message = scene_error(tmp_path, f"local x = 1\n{call}\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:2: {name} is not available to scenes: {why}")
    assert victim.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.lua", "victim.txt"]


def test_other_undefined_globals_are_still_nil(tmp_path):
    _, printed = run_scene(tmp_path, "print(no_such_global == nil, os.time() > 0, type(os.clock()))\n")
    assert printed == ["true\ttrue\tnumber"]


def test_io_open_for_writing_is_refused(tmp_path):
    _, printed = run_scene(tmp_path, "print(io.open('new.txt', 'w'))\nprint(io.open('new.txt', 'a+'))\n")
    assert printed == ["nil\tio.open: scenes may only read files, not open them with mode 'w'",
                       "nil\tio.open: scenes may only read files, not open them with mode 'a+'"]
    assert not (tmp_path / "new.txt").exists()


@pytest.mark.parametrize("name", ["../outside.txt", "sub/../../outside.txt"])
def test_io_open_outside_the_scene_folder_is_refused(tmp_path, name):
    folder = tmp_path / "scene"
    (tmp_path / "outside.txt").write_text("secret")
    _, printed = run_scene(folder, f"print(io.open('{name}'))\n")
    assert printed == [f"nil\t{name!r} is outside the scene's folder {folder.resolve()}"]


def test_io_open_of_an_absolute_path_is_refused(tmp_path):
    _, printed = run_scene(tmp_path, "print(io.open('/etc/passwd'))\n")
    assert printed == [f"nil\t'/etc/passwd' is outside the scene's folder {tmp_path.resolve()}"]


def test_io_open_through_a_symlink_out_of_the_folder_is_refused(tmp_path):
    folder = tmp_path / "scene"
    folder.mkdir()
    (tmp_path / "outside.txt").write_text("secret")
    (folder / "link.txt").symlink_to(tmp_path / "outside.txt")
    _, printed = run_scene(folder, "print(io.open('link.txt'))\n")
    assert printed == [f"nil\t'link.txt' is outside the scene's folder {folder.resolve()}"]


def test_io_open_of_a_missing_file_returns_nil_and_message(tmp_path):
    _, printed = run_scene(tmp_path, "local f, e = io.open('nope.txt')\nprint(f, e)\n")
    assert printed == [f"nil\tnope.txt: no such file beside the scene (tried {tmp_path.resolve() / 'nope.txt'})"]


def test_io_lines_of_a_missing_file_is_an_error_with_the_line(tmp_path):
    message = scene_error(tmp_path, "\nfor l in io.lines('nope.txt') do end\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:2: nope.txt: no such file beside the scene")


def test_binary_chunks_are_refused(tmp_path):
    text = ("local f = function() return 1 end\n"
            "print(load(string.dump(f)))\n"
            "print(loadstring(string.dump(f)))\n"
            "print(load(string.dump(f), 'x', 'b'))\n")
    _, printed = run_scene(tmp_path, text)
    assert printed == ["nil\tattempt to load a binary chunk (mode is 't')"] * 3


def test_load_of_text_runs_in_the_sandbox(tmp_path):
    _, printed = run_scene(tmp_path, "print(load('return 1 + 2')())\n"
                                     "print(pcall(load('return os.execute')))\n")
    assert printed[0] == "3"
    assert printed[1].startswith("false\t")
    assert "os.execute is not available to scenes" in printed[1]


def test_python_attributes_of_a_node_are_refused(tmp_path):
    text = "n = gr.node('n')\nlocal ok, e = pcall(function() return n._py.__class__ end)\nprint(ok, e)\n"
    _, printed = run_scene(tmp_path, text)
    assert printed == ["false\tPython attributes are not visible to scenes"]


def test_python_attribute_access_names_the_scene_line(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\n\nlocal c = n._py.__class__\n")
    assert message == f"{tmp_path / 'scene.lua'}:3: Python attributes are not visible to scenes"


def test_python_attribute_write_is_refused(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\nn._py.name = 'hacked'\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: Python attributes are not visible to scenes"


def test_calling_a_python_object_names_the_scene_line(tmp_path):
    message = scene_error(tmp_path, "n = gr.node('n')\nn._py()\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:2: ")
    assert "not callable" in message


def test_python_error_in_a_module_names_the_module_line(tmp_path):
    write_scene(tmp_path, "n = gr.node('n')\nlocal x = n._py.x\n", "mod.lua")
    message = scene_error(tmp_path, "require('mod')\n")
    assert message == f"{tmp_path / 'mod.lua'}:2: Python attributes are not visible to scenes"


def test_require_outside_the_folder_is_refused(tmp_path):
    message = scene_error(tmp_path, "require('/etc/passwd')\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:1: require('/etc/passwd'): ")
    assert "is outside the scene's folder" in message


# -- what a scene may do -------------------------------------------------------------------

DATA = "first line\nsecond line\n\nlast"


def test_io_open_beside_the_scene_lines(tmp_path):
    write_scene(tmp_path, DATA, "data.txt")
    text = "local f = assert(io.open('data.txt', 'r'))\nfor l in f:lines() do print('[' .. l .. ']') end\nf:close()\n"
    _, printed = run_scene(tmp_path, text)
    assert printed == ["[first line]", "[second line]", "[]", "[last]"]


def test_io_open_beside_the_scene_read_all(tmp_path):
    write_scene(tmp_path, DATA, "data.txt")
    text = ("local f = io.open('data.txt')\nlocal all = f:read('*a')\n"
            "print(all == 'first line\\nsecond line\\n\\nlast', #all)\n")
    _, printed = run_scene(tmp_path, text)
    assert printed == ["true\t28"]


def test_io_open_read_line_by_line(tmp_path):
    write_scene(tmp_path, DATA, "data.txt")
    text = ("local f = io.open('data.txt', 'rb')\nprint(f:read('*l'))\nprint(f:read())\n"
            "print(f:read('a'))\n")
    _, printed = run_scene(tmp_path, text)
    assert printed == ["first line", "second line", "\nlast"]


def test_io_open_in_a_subfolder(tmp_path):
    write_scene(tmp_path, "hello", "assets/data.txt")
    _, printed = run_scene(tmp_path, "print(io.open('assets/data.txt'):read('*a'))\n")
    assert printed == ["hello"]


def test_io_lines_beside_the_scene(tmp_path):
    write_scene(tmp_path, "a\nb", "data.txt")
    _, printed = run_scene(tmp_path, "for l in io.lines('data.txt') do print(l) end\n")
    assert printed == ["a", "b"]


def test_require_runs_a_module_beside_the_scene_once(tmp_path):
    write_scene(tmp_path, "count = (count or 0) + 1\nshared = gr.node('shared')\nreturn 'mod value'\n",
                "mymod.lua")
    text = ("local a = require('mymod')\nlocal b = require('mymod')\n"
            "print(count, a, b, shared ~= nil)\n")
    _, printed = run_scene(tmp_path, text)
    assert printed == ["1\tmod value\tmod value\ttrue"]


def test_require_of_a_module_without_return_value_gives_true(tmp_path):
    write_scene(tmp_path, "x = 1\n", "plain.lua")
    _, printed = run_scene(tmp_path, "print(require('plain'))\n")
    assert printed == ["true"]


def test_require_dotted_name_is_a_subfolder(tmp_path):
    write_scene(tmp_path, "return 'nested'\n", "lib/util.lua")
    _, printed = run_scene(tmp_path, "print(require('lib.util'))\n")
    assert printed == ["nested"]


def test_old_lua_names_exist(tmp_path):
    text = ("print(unpack({1, 2, 3}))\n"
            "print(table.getn({4, 5, 6, 7}))\n"
            "local words = {}\nfor w in string.gfind('one two  three', '%a+') do words[#words + 1] = w end\n"
            "print(table.concat(words, ','))\n"
            "print(math.mod(7, 3), math.pow(2, 10))\n")
    _, printed = run_scene(tmp_path, text)
    assert printed == ["1\t2\t3", "4", "one,two,three", "1\t1024.0"]


def test_leading_hash_line_is_allowed(tmp_path):
    _, printed = run_scene(tmp_path, "#!/usr/bin/env rtpy\nprint('ran')\n")
    assert printed == ["ran"]


def test_line_numbers_after_a_leading_hash_line_are_right(tmp_path):
    message = scene_error(tmp_path, "#!/usr/bin/env rtpy\n\n\ns = gr.nh_sphere('s', {0, 0, 0}, -1)\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:4: gr.nh_sphere: argument 3 (radius)")


def test_hash_on_a_later_line_is_a_syntax_error(tmp_path):
    message = scene_error(tmp_path, "# first line is fine\n# the second is not\n")
    assert message == f"{tmp_path / 'scene.lua'}:2: unexpected symbol near '#'"


def test_leading_hash_line_in_a_module_is_allowed(tmp_path):
    write_scene(tmp_path, "# a module\nmodval = 42\n", "hashmod.lua")
    _, printed = run_scene(tmp_path, "require('hashmod')\nprint(modval)\n")
    assert printed == ["42"]


# -- the course's own files ----------------------------------------------------------------

@needs_corpus
def test_course_readobj_reads_the_cow(tmp_path):
    """readobj.lua uses io.open, file:lines, string.find and string.gfind (Lua 5.0)."""
    shutil.copy(OLD / "readobj.lua", tmp_path)
    shutil.copy(OLD / "cow.obj", tmp_path)
    text = ("require('readobj')\nlocal verts, faces = readobj('cow.obj')\n"
            "print(#verts, #faces, verts[1][1], faces[1][1])\n"
            "cow = gr.mesh('cow', verts, faces)\n")
    jobs, printed = run_scene(tmp_path, text)
    lines = (OLD / "cow.obj").read_text().splitlines()
    n_verts = sum(1 for l in lines if l.startswith("v "))
    n_faces = sum(1 for l in lines if l.startswith("f "))
    first_v = next(l for l in lines if l.startswith("v ")).split()[1]
    first_f = next(l for l in lines if l.startswith("f ")).split()[1]
    count, faces, x, f1 = printed[0].split("\t")
    assert (int(count), int(faces)) == (n_verts, n_faces)
    assert float(x) == pytest.approx(float(first_v))
    assert int(float(f1)) == int(first_f.split("/")[0]) - 1  # 0-based


@needs_corpus
def test_course_icosa_fails_at_its_second_line(tmp_path):
    """icosa.lua starts three lines with '#': only the first may be."""
    from rtpy.lua.runtime import SceneError, load_scene
    with pytest.raises(SceneError) as info:
        load_scene(OLD / "icosa.lua", echo=lambda *a: None)
    assert str(info.value) == f"{OLD / 'icosa.lua'}:2: unexpected symbol near '#'"


@pytest.mark.parametrize("name, said", [
    ("a\\0b.obj", "'a\\x00b.obj' holds a NUL character, which no file name may"),
    ("a" * 300 + ".obj", f"'{'a' * 300}.obj' names no file: File name too long"),
    ("loop.obj", "'loop.obj' names no file: Symlink loop from"),
])
def test_a_name_that_names_no_file_is_said_with_the_gr_call(tmp_path, name, said):
    """Before, Python's own words with no gr function ("embedded null byte", "[Errno
    36] File name too long: ...", "Symlink loop from ...")."""
    (tmp_path / "loop.obj").symlink_to(tmp_path / "loop.obj")
    message = scene_error(tmp_path, f"m = gr.mesh('m', '{name}')\n")
    assert message.startswith(f"{tmp_path / 'scene.lua'}:1: gr.mesh: {said}"), message


def test_a_string_that_is_not_utf8_is_said_so(tmp_path):
    path = tmp_path / "scene.lua"
    path.write_bytes(b"s = gr.nh_sphere('caf\\233', {0, 0, 0}, 1)\n")
    message = scene_error(tmp_path, path.read_text(encoding="latin-1"), render=False)
    assert message == (f"{path}:1: a string is not UTF-8 text (byte b'\\xe9' at 3); rtpy "
                       "reads scene strings as UTF-8")


def test_a_byte_order_mark_is_skipped_as_lua_skips_it(tmp_path):
    _, printed = run_scene(tmp_path, "\ufeffprint('after the mark')\n")
    assert printed == ["after the mark"]


def test_collectgarbage_is_there(tmp_path):
    _, printed = run_scene(tmp_path, "collectgarbage()\nprint(collectgarbage('count') > 0)\n")
    assert printed == ["true"]


@pytest.mark.parametrize("call, said", [
    ("m = gr.mesh('m', 'meshes')", "gr.mesh: argument 2: {folder} is a folder, not an OBJ file"),
    ("t = gr.bitmap_texture('meshes')", "gr.bitmap_texture: argument 1 (file): {folder} is a "
                                        "folder, not an image"),
    ("print(io.open('meshes'))", None),
])
def test_a_folder_named_as_a_file_is_said_to_be_one(tmp_path, call, said):
    """(Before: "not found", though the folder is there.)"""
    folder = tmp_path / "meshes"
    folder.mkdir()
    if said is None:  # io.open returns nil and the message, as Lua's does
        _, printed = run_scene(tmp_path, call + "\n")
        assert printed == [f"nil\tmeshes: a folder, not a file (tried {folder})"]
        return
    message = scene_error(tmp_path, call + "\n")
    assert message == f"{tmp_path / 'scene.lua'}:1: " + said.format(folder=folder)
