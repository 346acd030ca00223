"""rtpy/sweep.py and `rtpy sweep`: what accuracy costs in time.

The image error against hand-computed values, the knobs a scene calls for, sweeps whose
errors fall as the level rises (so a level that did not reach the render would fail
them), the timing, and the command line's table, JSON, plot, pictures and errors.
Renders are 24x24 at most.
"""
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from rtpy import sweep as S
from rtpy.cli import parser
from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render import loop
from rtpy.render.options import RenderOptions

from .conftest import SPHERE_SCENE, run_cli, write_scene

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def job(name):
    return load_scene(SCENES / name, echo=lambda *a: None)[0]


def sweep(*args, **kw):
    return [step for step, _ in S.sweep_levels(*args, **kw)]


# -- image_error ------------------------------------------------------------------

def test_the_same_picture_has_no_error():
    img = np.random.default_rng(1).integers(0, 256, (12, 10, 3), dtype=np.uint8)
    assert S.image_error(img, img.copy()) == S.NO_ERROR


def test_rmse_and_pixels_off_are_those_of_the_8_bit_channels():
    ref = np.full((4, 4, 3), 100, np.uint8)
    test = ref.copy()
    test[0, 0, 1] = 110  # one pixel 10 levels off in one channel
    test[2, 3, 0] = 101  # one pixel 1 level off: within the 1/255 tolerance
    e = S.image_error(ref, test)
    assert e.rmse == pytest.approx(np.sqrt((10 ** 2 + 1) / 48) / 255, rel=1e-12)
    assert e.off == 1 / 16
    assert 0 < e.flip < 1


def test_flip_grows_with_the_difference():
    rng = np.random.default_rng(2)
    ref = rng.integers(40, 200, (32, 32, 3), dtype=np.uint8)
    noise = rng.integers(-1, 2, ref.shape)
    errors = [S.image_error(ref, (ref + k * noise).astype(np.uint8)).flip for k in (1, 5, 25)]
    assert errors[0] < errors[1] < errors[2]


def test_pictures_of_different_sizes_are_refused():
    with pytest.raises(ValueError, match="different sizes"):
        S.image_error(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8))


# -- the knobs ------------------------------------------------------------------------

@pytest.mark.parametrize("scene, flags", [("demo.lua", "a"), ("mirrors.lua", "ad"),
                                          ("room.lua", "as"), ("glass-area-light.lua", "ads")])
def test_a_knob_is_swept_only_where_it_changes_the_picture(scene, flags):
    knobs = S.knobs_called_for(build_world(job(scene)).features)
    assert "".join(k.flag for k in knobs) == flags


def test_the_levels_are_the_command_lines_and_the_references_of_a_and_d_beyond_it():
    def parses(flag, level):
        try:
            parser().parse_args(["sweep", "x.lua", f"-{flag}", str(level)])
            return True
        except SystemExit:
            return False
    for knob in S.KNOBS.values():
        assert list(knob.levels) == sorted(set(knob.levels)) and knob.reference > knob.levels[-1]
        assert all(parses(knob.flag, level) for level in knob.levels)
        assert parses(knob.flag, knob.reference) == (knob.flag == "s")
    assert (S.KNOBS["a"].reference, S.KNOBS["d"].reference) == (4, 64)


# -- sweeps -----------------------------------------------------------------------------

def errors(steps):
    return [s.error.flip for s in steps if not s.is_reference]


def test_shadow_rays_sweep_falls_towards_the_reference():
    steps = sweep(job("room.lua"), S.KNOBS["s"], RenderOptions(size=(24, 24)))
    assert [s.level for s in steps] == [0, 1, 2, 3, 5, 10]
    assert steps[-1].is_reference and steps[-1].error == S.NO_ERROR
    e = errors(steps)
    assert all(x > 0 for x in e)
    assert e[0] > e[1] > e[-1]  # unshadowed, one ray, 5x5 against 10x10
    assert [s.rays for s in steps] == sorted(s.rays for s in steps)
    assert all(s.seconds > 0 for s in steps)


def test_depth_sweep_falls_towards_the_reference():
    steps = sweep(job("mirrors.lua"), S.KNOBS["d"], RenderOptions(size=(24, 16)))
    e = errors(steps)
    assert e[0] > e[1] > e[2] and e[0] > 5 * e[-1]
    rays = [s.rays for s in steps]
    assert rays == sorted(rays) and rays[0] < rays[1]


def test_antialiasing_sweep_keeps_the_fixed_settings_and_falls():
    base = RenderOptions(size=(16, 16), depth=2)
    measured = list(S.sweep_levels(job("mirrors.lua"), S.KNOBS["a"], base))
    steps = [step for step, _ in measured]
    assert all(image.shape == (16, 16, 3) and image.dtype == np.uint8 for _, image in measured)
    e = errors(steps)
    assert e[0] > e[2] > e[3] > 0
    _, at_depth_2 = loop.render(job("mirrors.lua"), base)
    _, at_depth_0 = loop.render(job("mirrors.lua"), RenderOptions(size=(16, 16)))
    assert steps[0].rays == at_depth_2.total_rays > at_depth_0.total_rays


def test_a_level_is_the_fewest_seconds_of_its_runs_after_a_warm_up(monkeypatch):
    """render is replaced by one that reports scripted seconds, 0.25 s of them building
    the World: the reference (a warm-up, one run), then each level (a warm-up, 3 runs)."""
    sizes = []
    seconds = iter([9.0, 0.5] + [9.0, 0.375, 0.625, 0.75] + [9.0, 0.875, 0.75, 1.0])
    real = loop.render

    def render(job, options):
        sizes.append(options.size)
        image, stats = real(job, options)
        stats.render_seconds = next(seconds) + 0.25
        stats.stage_seconds["compile_world"] = 0.25
        return image, stats
    monkeypatch.setattr(loop, "render", render)
    knob = S.Knob("a", "antialias", "anti-aliasing", (0, 1), 2)
    steps = sweep(job("demo.lua"), knob, RenderOptions(size=(12, 10)), runs=3)
    warm, size = S.WARM_UP_SIZE, (12, 10)
    assert sizes == [warm, size] + [warm, size, size, size] * 2
    assert [(s.level, s.seconds) for s in steps] == [(0, 0.375), (1, 0.75), (2, 0.5)]


# -- the table and the plot -----------------------------------------------------------

def test_the_table_keeps_its_columns():
    e = S.ImageError(0.0123, 0.00002, 0.5)
    steps = [S.Step("s", 0, 0.5, 1000, e, False), S.Step("s", 1, 1.25, 2500, S.NO_ERROR, False),
             S.Step("s", 10, 12.0, 123_456_789, S.NO_ERROR, True)]
    rows = [S.format_step(s, unit_seconds=0.5) for s in steps]
    means = [S.KNOBS["s"].describe(s.level) for s in steps]
    assert {row.index(m) for row, m in zip(rows, means)} == {S.HEADER.index("means")}
    assert rows[0].split()[:8] == ["-s", "0", "0.500", "1.0", "1,000", "0.0123", "2.0e-05",
                                   "50.00%"]
    assert "2.5" in rows[1].split() and "the reference's picture" in rows[1]
    assert "123,456,789" in rows[2] and "reference" in rows[2] and "24.0" in rows[2].split()
    assert S.format_step(steps[0], unit_seconds=0.0).split()[3] == "nan"  # a first level of 0 s


def test_the_plot_names_levels_it_cannot_draw():
    drawn = [S.Step("d", 0, 0.1, 10, S.ImageError(0.05, 0.1, 0.2), False),
             S.Step("d", 1, 0.2, 20, S.NO_ERROR, False), S.Step("d", 64, 0.3, 30, S.NO_ERROR, True)]
    none = [S.Step("s", 0, 0.1, 10, S.NO_ERROR, False), S.Step("s", 10, 0.2, 20, S.NO_ERROR, True)]
    fig = S.figure("title", {"d": drawn, "s": none})
    ax = fig.axes[0]
    assert [len(line.get_xdata()) for line in ax.lines] == [1, 0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == [
        "-d: recursion depth (reference -d 64; -d 1: the reference's picture)",
        "-s: shadow rays per area light (reference -s 10; -s 0: the reference's picture)"]


# -- the command line ---------------------------------------------------------------------

@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_sweep_prints_a_table_and_writes_json_a_plot_and_the_pictures(in_tmp):
    old = Image.new("RGB", (3, 3))
    old.save(in_tmp / "cost.png")
    code, out, err = run_cli("sweep", SCENES / "room.lua", "--size", "16x16", "-k", "s", "-a", "1",
                             "--plot", "cost.png", "--json", "cost.json", "--images", "levels")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert "Sweeping" in lines[0] and "(16x16)" in lines[0] and "-a 1 -d 0 -s 1" in lines[0]
    assert lines[1].startswith("Transform order: ")
    assert ("-s: shadow rays per area light; reference -s 10 (10x10 shadow rays per area light)"
            in lines)
    assert sum(line.lstrip().startswith("-s ") for line in lines) == 6
    assert "reference" in [line for line in lines if line.lstrip().startswith("-s 10")][0]
    data = json.loads((in_tmp / "cost.json").read_text())
    assert [s["level"] for s in data["sweeps"]["s"]["steps"]] == [0, 1, 2, 3, 5, 10]
    assert data["sweeps"]["s"]["reference"] == 10 and data["runs"] == 1
    assert data["size"] == [16, 16] and data["fixed"]["antialias"] == 1
    with Image.open(in_tmp / "cost.png") as plot:  # the old file replaced by the plot
        assert plot.format == "PNG" and plot.size == (700, 450)
    assert sorted(p.name for p in in_tmp.iterdir()) == ["cost.json", "cost.png", "levels"]
    pictures = {p.name: np.asarray(Image.open(p)) for p in (in_tmp / "levels").iterdir()}
    assert sorted(pictures) == [f"room-s{k}.png" for k in (0, 1, 10, 2, 3, 5)]
    unshadowed, reference = pictures["room-s0.png"], pictures["room-s10.png"]
    assert unshadowed.shape == (16, 16, 3) and (unshadowed != reference).any()
    rmse = data["sweeps"]["s"]["steps"][0]["error"]["rmse"]  # the error of the picture written
    assert rmse == pytest.approx(np.sqrt(np.mean(((unshadowed / 255.0) - reference / 255.0) ** 2)))
    # the flags reach the renders: -a 1 is 4 camera rays a pixel, and room.lua's one
    # area light at -s 0 casts no shadow ray
    assert data["sweeps"]["s"]["steps"][0]["rays"] == 4 * 16 * 16


def test_every_flag_reaches_the_renders(in_tmp, monkeypatch):
    """-d, -s, -p, -n and --size as the renders' options, --runs as their number."""
    seen = []
    real = loop.render

    def render(job, options):
        seen.append(options)
        return real(job, options)
    monkeypatch.setattr(loop, "render", render)
    code, out, err = run_cli("sweep", SCENES / "glass-area-light.lua", "-k", "a", "-d", "2",
                             "-s", "2", "-p", "-n", "--size", "12x8", "--runs", "2",
                             "--json", "s.json")
    assert (code, err) == (0, "")
    full = [o for o in seen if o.size == (12, 8)]
    assert len(full) == 1 + 2 * 4  # the reference once, each of the 4 levels twice
    assert {(o.depth, o.shadow_grid, o.smooth, o.use_bounds) for o in seen} == {(2, 2, True, False)}
    assert [o.antialias for o in full] == [4, 0, 0, 1, 1, 2, 2, 3, 3]
    data = json.loads((in_tmp / "s.json").read_text())
    assert data["fixed"] == {"antialias": 0, "depth": 2, "shadow_grid": 2, "smooth": True,
                             "use_bounds": False} and data["runs"] == 2
    _, direct = real(job("glass-area-light.lua"),
                     RenderOptions(size=(12, 8), depth=2, shadow_grid=2, smooth=True,
                                   use_bounds=False))
    assert data["sweeps"]["a"]["steps"][0]["rays"] == direct.total_rays


def test_the_first_of_several_renders_is_swept(in_tmp):
    two = SPHERE_SCENE + SPHERE_SCENE.splitlines()[-1].replace("8, 8", "6, 4") + "\n"
    scene = write_scene(in_tmp, two)
    code, out, err = run_cli("sweep", scene, "--json", "s.json")
    assert code == 0, err
    assert "(8x8)" in out and "the first of its 2 gr.render calls" in out
    assert json.loads((in_tmp / "s.json").read_text())["size"] == [8, 8]


def test_a_knob_the_scene_does_not_call_for_is_named_and_skipped(in_tmp):
    code, out, err = run_cli("sweep", SCENES / "room.lua", "--size", "8x8", "-k", "d", "-k", "a")
    assert code == 0, err
    assert "-d is not swept: no material reflects or refracts in this scene" in out
    assert "-d: " not in out and "-a: anti-aliasing" in out


def test_nothing_to_sweep_is_a_usage_error(in_tmp):
    code, out, err = run_cli("sweep", SCENES / "room.lua", "-k", "d", "-q")
    assert (code, out) == (2, "")
    assert err == (f"rtpy: error: nothing to sweep: -d changes nothing in {SCENES / 'room.lua'}"
                   " (no material reflects or refracts)\n")


def test_quiet_sweep_prints_the_tables_only(in_tmp):
    scene = write_scene(in_tmp, "print('from the scene')\n" + SPHERE_SCENE)
    code, out, err = run_cli("sweep", scene, "-q")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[:3] == ["", "-a: anti-aliasing; reference -a 4 (16x16 rays per pixel)", S.HEADER]
    assert len(lines) == 3 + 5 and "from the scene" not in out


def test_sweep_errors_are_one_line(in_tmp):
    code, out, err = run_cli("sweep", in_tmp / "missing.lua")
    assert code == 1 and err == f"rtpy: error: {in_tmp / 'missing.lua'}: scene file not found\n"
    code, out, err = run_cli("sweep", SCENES / "room.lua", "-k", "x")
    assert code == 2 and len(err.splitlines()) == 1 and "invalid choice: 'x'" in err
    scene = write_scene(in_tmp, "x = 1\n", "empty.lua")
    code, out, err = run_cli("sweep", scene)
    assert code == 1 and err.startswith(f"rtpy: error: {scene}") and "never calls gr.render" in err


@pytest.mark.parametrize("option, path, said", [
    ("--images", "a-file", "a-file: is a file, not a folder to write the pictures in"),
    ("--json", "a-folder", "cannot write the figures to a-folder: it is a folder, not a file"),
    ("--plot", "a-folder", "cannot write the plot to a-folder: it is a folder, not a file"),
    ("--json", "a-file/s.json", "cannot write the figures to a-file/s.json: a-file is a file, "
                                "not a folder"),
    ("--plot", "a-file/new/p.png", "cannot write the plot to a-file/new/p.png: a-file is a file, "
                                   "not a folder"),
])
def test_a_path_that_cannot_be_written_fails_before_any_render(in_tmp, monkeypatch, option,
                                                               path, said):
    """Before any render, and in words (before, "[Errno 17] File exists: 'a-file'")."""
    (in_tmp / "a-file").write_text("")
    (in_tmp / "a-folder").mkdir()
    monkeypatch.setattr(loop, "render", lambda *a: pytest.fail("rendered"))
    code, out, err = run_cli("sweep", SCENES / "room.lua", option, path)
    assert code == 1 and err == f"rtpy: error: {said}\n"
    assert (in_tmp / "a-file").read_text() == ""
    assert sorted(p.name for p in in_tmp.iterdir()) == ["a-file", "a-folder"]


@pytest.mark.parametrize("module, package, options", [
    ("flip_evaluator", "flip-evaluator", []), ("matplotlib", "matplotlib", ["--plot", "p.png"])])
def test_a_missing_library_is_named_before_anything_renders(in_tmp, monkeypatch, module, package,
                                                            options):
    import importlib.util
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == module else find_spec(name, *a))
    code, out, err = run_cli("sweep", in_tmp / "not-even-a-scene.lua", *options)
    assert code == 1 and out == ""
    assert err == (f"rtpy: error: rtpy sweep needs {package}, which is not installed: "
                   f"pip install {package} (or, in rtpy's checkout: pip install -e '.[sweep]')\n")


def test_matplotlib_is_needed_only_for_a_plot(in_tmp, monkeypatch):
    import importlib.util
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: SimpleNamespace()
                        if name != "matplotlib" else None)
    code, out, err = run_cli("sweep", in_tmp / "missing.lua")  # no --plot: matplotlib not needed
    assert code == 1 and "scene file not found" in err
