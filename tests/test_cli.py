"""The command line's error handling: broken scenes (exit 1) and usage errors (exit 2).

A broken scene ends with ONE stderr line, `rtpy: error: FILE:LINE: gr.FUNCTION: ...`,
and no traceback unless --debug. Nothing here renders except the few tests at the
end, at 8x8.
"""
import os
import subprocess
import sys
import time

import pytest

from .conftest import SPHERE_SCENE, run_cli, write_scene


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    """Outputs a scene names are relative to the current folder: keep them in tmp_path."""
    monkeypatch.chdir(tmp_path)


def cli_error(tmp_path, text, *options, name="scene.lua"):
    """Run a broken scene; check the common shape and return the one error line."""
    path = write_scene(tmp_path, text, name)
    code, out, err = run_cli("render", path, *options)
    assert code == 1, (code, out, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    line = lines[0]
    assert line.startswith("rtpy: error: "), line
    assert str(path) in line, line  # names the scene file
    return line


# -- broken scenes ---------------------------------------------------------------

def test_lua_syntax_error_names_file_and_line(tmp_path):
    line = cli_error(tmp_path, "-- a comment\nx = = 1\n")
    assert f"{tmp_path / 'scene.lua'}:2:" in line
    assert "unexpected symbol near '='" in line


def test_unknown_gr_function_is_named(tmp_path):
    line = cli_error(tmp_path, "\n\ns = gr.spherez('s')\n")
    assert "scene.lua:3: gr.spherez is not a function rtpy knows" in line


def test_wrong_argument_count_names_function_and_expected_arguments(tmp_path):
    line = cli_error(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0})\n")
    assert "scene.lua:1: gr.nh_sphere: expects 3 arguments (name, centre, radius), got 2" in line


def test_wrong_argument_type_names_the_argument(tmp_path):
    line = cli_error(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0}, 'big')\n")
    assert ("scene.lua:1: gr.nh_sphere: argument 3 (radius) must be a number, "
            "got the string 'big'") in line


def test_nan_coordinate_is_refused(tmp_path):
    line = cli_error(tmp_path, "x = 1\ns = gr.nh_sphere('s', {0, 0/0, 0}, 1)\n")
    assert "scene.lua:2: gr.nh_sphere: argument 2 (centre)[2] is NaN" in line


def test_negative_radius_is_refused(tmp_path):
    line = cli_error(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0}, -1)\n")
    assert "scene.lua:1: gr.nh_sphere: argument 3 (radius) must be positive, got -1" in line


@pytest.mark.parametrize("size", ["-2", "0"])
def test_negative_or_zero_box_size_is_refused(tmp_path, size):
    line = cli_error(tmp_path, f"b = gr.nh_box('b', {{0, 0, 0}}, {size})\n")
    assert f"scene.lua:1: gr.nh_box: argument 3 (size) must be positive, got {size}" in line


def test_missing_obj_file_names_the_path_tried(tmp_path):
    line = cli_error(tmp_path, "m = gr.mesh('cow', 'nocow.obj')\n")
    assert "scene.lua:1: gr.mesh: argument 2: OBJ file not found" in line
    assert f"(tried {tmp_path.resolve() / 'nocow.obj'})" in line


def test_missing_module_names_the_path_tried(tmp_path):
    line = cli_error(tmp_path, "require('buckyball')\n")
    assert "scene.lua:1: require('buckyball'): module not found" in line
    assert f"(tried {tmp_path.resolve() / 'buckyball.lua'})" in line


RENDER_CALL = ("gr.render(gr.node('root'), 'out.png', 8, 8, {{0, 0, 5}}, {view}, {up}, 50,"
               " {{0.1, 0.1, 0.1}}, {lights})\n")


def test_zero_length_view_vector_is_refused(tmp_path):
    text = RENDER_CALL.format(view="{0, 0, 0}", up="{0, 1, 0}", lights="{}")
    line = cli_error(tmp_path, text)
    assert "scene.lua:1: gr.render: argument 6 (view) has zero length" in line


def test_zero_length_up_vector_is_refused(tmp_path):
    text = RENDER_CALL.format(view="{0, 0, -1}", up="{0, 0, 0}", lights="{}")
    line = cli_error(tmp_path, text)
    assert "scene.lua:1: gr.render: argument 7 (up) has zero length" in line


def test_light_list_with_a_non_light_is_refused(tmp_path):
    text = "l = gr.light({0, 5, 0}, {1, 1, 1}, {1, 0, 0})\n" + RENDER_CALL.format(
        view="{0, 0, -1}", up="{0, 1, 0}", lights="{l, gr.node('n')}")
    line = cli_error(tmp_path, text)
    assert "scene.lua:2: gr.render: argument 10 (lights)[2] must be a light, got a Node" in line


def test_set_material_with_a_non_material_is_refused(tmp_path):
    line = cli_error(tmp_path, "n = gr.node('n')\nn:set_material(gr.light({0, 0, 0}, {1, 1, 1}, {1, 0, 0}))\n")
    assert ("scene.lua:2: node 'n':set_material: argument 1 (material) must be a material, "
            "got a PointLight") in line


def test_rotate_about_axis_w_is_refused(tmp_path):
    line = cli_error(tmp_path, "n = gr.node('n')\nn:rotate('w', 30)\n")
    assert "scene.lua:2: node 'n':rotate: argument 1 (axis) must be 'x', 'y' or 'z', got 'w'" in line


def test_scene_without_render_call_says_so(tmp_path):
    line = cli_error(tmp_path, "n = gr.node('n')\n")
    assert "the scene never calls gr.render, so there is nothing to render" in line


def test_missing_scene_file(tmp_path):
    code, out, err = run_cli("render", tmp_path / "nope.lua")
    assert code == 1
    assert err.splitlines() == [f"rtpy: error: {tmp_path / 'nope.lua'}: scene file not found"]


def test_debug_shows_the_traceback(tmp_path):
    path = write_scene(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0}, -1)\n")
    code, out, err = run_cli("render", path, "--debug")
    assert code == 1
    assert "Traceback (most recent call last)" in err
    assert "SceneError" in err
    assert "gr.nh_sphere: argument 3 (radius) must be positive" in err


def test_debug_traceback_from_the_real_command(tmp_path):
    """The console entry point itself: one line without --debug, a traceback with it."""
    path = write_scene(tmp_path, "x = = 1\n")
    plain = subprocess.run([sys.executable, "-m", "rtpy", "render", str(path)],
                           capture_output=True, text=True)
    assert plain.returncode == 1
    assert plain.stderr.splitlines() == [
        f"rtpy: error: {path}:1: unexpected symbol near '='"]
    debug = subprocess.run([sys.executable, "-m", "rtpy", "render", str(path), "--debug"],
                           capture_output=True, text=True)
    assert debug.returncode == 1
    assert "Traceback (most recent call last)" in debug.stderr


def test_python_attribute_access_is_one_clear_line(tmp_path):
    line = cli_error(tmp_path, "n = gr.node('n')\n\nprint(n._py.__class__)\n")
    assert "scene.lua:3: Python attributes are not visible to scenes" in line


# -- usage errors: exit 2, one line ------------------------------------------------

@pytest.mark.parametrize("options, expected", [
    (["-a", "4"], "argument -a: must be from 0 to 3, got 4"),
    (["-d", "11"], "argument -d: must be from 0 to 10, got 11"),
    (["-s", "-1"], "argument -s: must be from 0 to 10, got -1"),
    (["-a", "x"], "argument -a: expected a whole number from 0 to 3, got 'x'"),
    (["--size", "0x5"], "argument --size: width and height must be from 1 to 16384, got '0x5'"),
    (["--size", "abc"], "argument --size: expected WIDTHxHEIGHT such as 512x512, got 'abc'"),
    (["--size", "\u0668x\u0668"], "argument --size: expected WIDTHxHEIGHT such as 512x512, "
                                  "got '\u0668x\u0668'"),  # (Arabic-Indic 8s: int() reads them)
    (["-a", "1_0"], "argument -a: expected a whole number from 0 to 3, got '1_0'"),
    (["--era", "1999"], "argument --era: invalid choice: '1999'"),
    (["--seed", "-1"], "argument --seed: must be from 0 to 2147483647, got -1"),
    (["--seed", "2147483648"], "argument --seed: must be from 0 to 2147483647, got 2147483648"),
])
def test_bad_option_is_a_one_line_usage_error(tmp_path, options, expected):
    path = write_scene(tmp_path, SPHERE_SCENE)
    code, out, err = run_cli("render", path, *options)
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("rtpy render: error: "), lines[0]
    assert expected in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "out.png").exists()


def test_usage_error_comes_before_the_scene_runs(tmp_path):
    """A bad option is reported even when the scene is broken too."""
    path = write_scene(tmp_path, "x = = 1\n")
    code, _, err = run_cli("render", path, "-d", "99")
    assert code == 2
    assert "argument -d" in err and "unexpected symbol" not in err


def test_a_broken_scene_fails_before_numba_is_imported(tmp_path):
    """Loading a scene (the Lua, the graph, its meshes and images) needs no numba, so a
    broken one is reported without the 0.2-0.6 s that importing numba takes."""
    broken = write_scene(tmp_path, "gr.render(gr.sphere('s'))\n")
    script = ("import sys\nfrom rtpy.lua.runtime import SceneError, load_scene\n"
              "for scene in sys.argv[2:]:\n    load_scene(scene)\n"
              "try:\n    load_scene(sys.argv[1])\nexcept SceneError:\n    print('refused')\n"
              "print('numba' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", script, str(broken), "scenes/csg.lua",
                           "scenes/textures.lua", "scenes/room.lua"],
                          capture_output=True, text=True, timeout=120,
                          cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["refused", "False"]


# -- output files ----------------------------------------------------------------

def _png_bytes():
    from PIL import Image
    import io
    buf = io.BytesIO()
    Image.new("RGB", (3, 2), (10, 20, 30)).save(buf, format="PNG")
    return buf.getvalue()


@pytest.mark.parametrize("where", ["before", "after"])
def test_failed_scene_leaves_existing_png_untouched(tmp_path, where):
    """Whether the error comes before or after the gr.render that names the image."""
    target = tmp_path / "out.png"
    original = _png_bytes()
    target.write_bytes(original)
    old = time.time() - 1000
    os.utime(target, (old, old))
    mtime = target.stat().st_mtime_ns
    broken = "s = gr.nh_sphere('s', {0, 0, 0}, -1)\n"
    text = broken + SPHERE_SCENE if where == "before" else SPHERE_SCENE + broken
    path = write_scene(tmp_path, text)
    code, _, err = run_cli("render", path)
    assert code == 1
    assert "gr.nh_sphere: argument 3 (radius) must be positive" in err
    assert target.read_bytes() == original
    assert target.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "scene.lua"]


LONG = "x" * 300


@pytest.mark.parametrize("output, said", [
    ("folder", "cannot write the image to folder: it is a folder, not a file"),
    ("a-file/out.png", "cannot write the image to a-file/out.png: a-file is a file, not a folder"),
    ("broken/out.png", "cannot write the image to broken/out.png: broken is a link to nothing"),
    (f"new/{LONG}/out.png", f"cannot write the image to new/{LONG}/out.png: File name too long"),
])
def test_an_image_that_cannot_be_written_fails_before_the_render(tmp_path, output, said):
    """Said at once and plainly: before, after the whole render (with -f), naming the
    temporary file ("[Errno 21] Is a directory: '.folder.x.tmp' -> 'folder'") or the
    wrong thing ("[Errno 17] File exists: 'a-file'"); and nothing made stays."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "broken").symlink_to(tmp_path / "nothing-here")
    path = write_scene(tmp_path, SPHERE_SCENE)
    code, out, err = run_cli("render", path, "-f", "-o", output)
    assert (code, err) == (1, f"rtpy: error: {said}\n")
    assert "Rendering" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "broken", "folder", "scene.lua"]
    assert not any((tmp_path / "folder").iterdir())


def test_a_job_that_cannot_be_written_leaves_no_folder_of_an_earlier_one(tmp_path):
    """Every job's image is checked before the first render, and the check makes no
    folder (before, 'new/' stayed behind though nothing was rendered)."""
    (tmp_path / "folder").mkdir()
    text = ("s = gr.sphere('s')\n"
            "gr.render(s, 'new/deeper/a.png', 4, 4, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, "
            "{0.1, 0.1, 0.1}, {})\n"
            "gr.render(s, 'folder', 4, 4, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, "
            "{0.1, 0.1, 0.1}, {})\n")
    code, _, err = run_cli("render", write_scene(tmp_path, text), "-f")
    assert (code, err) == (1, "rtpy: error: cannot write the image to folder: it is a "
                              "folder, not a file\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "scene.lua"]
    assert not any((tmp_path / "folder").iterdir())


def test_an_image_in_folders_not_yet_made_is_written_there(tmp_path):
    code, _, err = run_cli("render", write_scene(tmp_path, SPHERE_SCENE), "-q", "-o",
                           "new/deeper/out.png")
    assert (code, err) == (0, "")
    assert (tmp_path / "new/deeper/out.png").read_bytes().startswith(b"\x89PNG")


def test_an_image_named_by_a_link_replaces_the_file_it_names_not_the_link(tmp_path):
    (tmp_path / "real.png").write_bytes(b"old")
    (tmp_path / "link.png").symlink_to("real.png")
    code, _, err = run_cli("render", write_scene(tmp_path, SPHERE_SCENE), "-q", "-o", "link.png")
    assert (code, err) == (0, "")
    assert (tmp_path / "link.png").is_symlink()
    assert (tmp_path / "real.png").read_bytes().startswith(b"\x89PNG")


def test_every_image_of_a_scene_sent_to_a_pipe_goes_into_it(tmp_path):
    """-o at a FIFO (what -o /dev/stdout is in a pipe): each gr.render's image is
    written into it, in turn, by its own name (before, the second went to a new file
    'pipe_2', and with a device as root the device was swapped for a PNG file). A
    FIFO in tmp_path, so that a regression can harm nothing outside it."""
    import threading
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []

    def read_two():  # (each image opens the pipe, writes and closes it)
        for _ in range(2):
            with open(fifo, "rb") as f:
                got.append(f.read())
    reader = threading.Thread(target=read_two, daemon=True)
    reader.start()
    scene = SPHERE_SCENE + SPHERE_SCENE.splitlines(keepends=True)[-1]  # two gr.render calls
    code, _, err = run_cli("render", write_scene(tmp_path, scene), "-q", "-o", "pipe")
    reader.join(10)
    assert (code, err) == (0, "")
    assert fifo.is_fifo() and [g[:8] for g in got] == [b"\x89PNG\r\n\x1a\n"] * 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "scene.lua"]


@pytest.mark.parametrize("output, said", [
    ("x.jpg", "cannot write the image to x.jpg: rtpy writes PNG images, and .jpg names "
              "another format (use .png)"),
    ("newdir/", "cannot write the image to newdir/: it names a folder, not a file"),
    ("x.png/.", "cannot write the image to x.png/.: it names a folder, not a file"),
    ("", "cannot write the image to an empty name"),
])
def test_an_image_name_rtpy_cannot_honour_is_refused_before_the_render(tmp_path, output, said):
    """Before, x.jpg held PNG bytes, and newdir/ wrote a file named newdir."""
    code, out, err = run_cli("render", write_scene(tmp_path, SPHERE_SCENE), "-f", "-o", output)
    assert (code, err) == (1, f"rtpy: error: {said}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.lua"]


def test_a_scene_path_that_is_a_folder_is_said_to_be_one(tmp_path):
    code, _, err = run_cli("render", tmp_path)
    assert (code, err) == (1, f"rtpy: error: {tmp_path}: a folder, not a scene file\n")


@pytest.mark.parametrize("name", ["absolute", "../elsewhere.png"])
def test_a_scene_writes_no_image_outside_the_current_folder(tmp_path, monkeypatch, name):
    """The image name a scene gives gr.render stays inside the current folder (a
    scene could otherwise replace any file the user may write); -o still goes
    anywhere."""
    elsewhere = tmp_path / "elsewhere.png"
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    text = SPHERE_SCENE.replace("'out.png'", repr(str(elsewhere) if name == "absolute" else name))
    path = write_scene(work, text)
    code, out, err = run_cli("render", path, "-f")
    assert code == 1 and "outside the current folder; give -o PATH to write it there" in err, err
    assert not elsewhere.exists()
    code, _, err = run_cli("render", path, "--size", "4x4", "-f", "-o", elsewhere)
    assert code == 0 and elsewhere.is_file(), err


def test_a_scene_may_write_through_the_users_own_links(tmp_path):
    """The rule is on the name alone: a folder the user linked into the current one
    (renders -> a disk elsewhere) is theirs to write into."""
    disk = tmp_path / "disk"
    disk.mkdir()
    (tmp_path / "renders").symlink_to(disk)
    path = write_scene(tmp_path, SPHERE_SCENE.replace("'out.png'", "'renders/out.png'"))
    code, _, err = run_cli("render", path, "--size", "4x4", "-f")
    assert code == 0 and (disk / "out.png").is_file(), err


# -- a working scene (the only renders in this file: 8x8) -------------------------------

def test_good_scene_renders_and_reports_the_era(tmp_path):
    path = write_scene(tmp_path, SPHERE_SCENE)
    code, out, err = run_cli("render", path, "--size", "8x8", "-f")
    assert code == 0, err
    png = tmp_path / "out.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    assert Image.open(png).size == (8, 8)
    assert f"Rendering {path} -> out.png (8x8)" in out
    assert ("Transform order: 2015+ (each transform composed on the left, M = T·M): "
            "no era-specific call seen; the 2015+ order is the default") in out
    assert "Traceback" not in err


def test_a_render_that_compiles_says_so_once_and_keeps_it_out_of_the_stages(tmp_path,
                                                                            monkeypatch):
    """A first render waits a minute or more for numba: stderr says why once, as the
    first compilation starts, and the statistics report those seconds apart from every
    stage's. Here building the World raises numba's own "numba:compile" events (nested,
    as numba's are) around pauses, as a compilation of the BVH build would."""
    from numba.core import event
    from rtpy import cli
    from rtpy.render import loop
    build = loop.build_world

    def build_compiling(job):
        with event.trigger_event("numba:compile"):
            with event.trigger_event("numba:compile"):
                time.sleep(0.2)
        with event.trigger_event("numba:compile"):
            time.sleep(0.1)
        return build(job)
    path = write_scene(tmp_path, SPHERE_SCENE)
    monkeypatch.setattr(loop, "build_world", build_compiling)
    code, out, err = run_cli("render", path, "--size", "8x6", "-f")
    assert code == 0, err
    assert err.count(cli.COMPILING) == 1 and err.index(cli.COMPILING) < err.index("%"), err
    compiling = float(out.split("compiling kernels:")[1].split()[0])
    stage = float(out.split("compile_world")[1].split()[0])
    # (at least 0.3 s: with an empty cache the render's own kernels compile too)
    assert compiling >= 0.3 and stage < 0.2, out
    monkeypatch.setattr(loop, "build_world", build)
    code, out, err = run_cli("render", path, "--size", "8x6", "-f")
    assert code == 0 and cli.COMPILING not in err and "compiling kernels" not in out, (out, err)


def test_era_option_is_reported(tmp_path):
    path = write_scene(tmp_path, SPHERE_SCENE)
    code, out, err = run_cli("render", path, "--size", "4x4", "-f", "--era", "2005", "-o",
                             tmp_path / "forced.png")
    assert code == 0, err
    assert "Transform order: 2005 (each transform composed on the right, M = M·T): forced by --era" in out
    assert (tmp_path / "forced.png").is_file()
    assert not (tmp_path / "out.png").exists()


def test_public_python_api_renders_a_scene(tmp_path):
    import rtpy
    scene = tmp_path / "scene.lua"
    scene.write_text(SPHERE_SCENE)
    image, stats = rtpy.render_job(rtpy.load_scene(scene, echo=lambda *a: None)[0],
                               rtpy.RenderOptions(size=(5, 5)))
    assert image.shape == (5, 5, 3) and stats.primary_rays == 25
    assert image[2, 2, 0] > image[2, 2, 1]  # the red sphere fills the centre
