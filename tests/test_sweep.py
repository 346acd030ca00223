"""rtpy/sweep.py and `rtpy sweep`: what accuracy costs in time.

The image error against hand-computed values, the knobs a scene calls for, sweeps whose
errors fall as the level rises (so a level that did not reach the render would fail
them), and the command line's table, JSON, plot and errors. Renders are 16x16 to 24x24.
"""
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rtpy import sweep as S
from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render.options import RenderOptions

from .conftest import SPHERE_SCENE, run_cli, write_scene

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def job(name):
    return load_scene(SCENES / name, echo=lambda *a: None)[0]


# -- image_error ------------------------------------------------------------------

def test_the_same_picture_has_no_error():
    img = np.random.default_rng(1).integers(0, 256, (12, 10, 3), dtype=np.uint8)
    assert S.image_error(img, img.copy()) == S.ImageError(0.0, 0.0, 0.0)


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


# -- the knobs a scene calls for ----------------------------------------------------

@pytest.mark.parametrize("scene, flags", [("demo.lua", "a"), ("mirrors.lua", "ad"),
                                          ("room.lua", "as"), ("glass-area-light.lua", "ads")])
def test_a_knob_is_swept_only_where_it_changes_the_picture(scene, flags):
    knobs = S.knobs_called_for(build_world(job(scene)).features)
    assert "".join(k.flag for k in knobs) == flags


def test_the_command_line_offers_every_knob():
    from rtpy.cli import KNOB_FLAGS
    assert sorted(KNOB_FLAGS) == sorted(S.KNOBS)


def test_every_level_is_one_the_command_line_or_the_reference_takes():
    for knob in S.KNOBS.values():
        assert list(knob.levels) == sorted(set(knob.levels)) and knob.reference > knob.levels[-1]
    assert S.KNOBS["a"].levels[-1] == 3 and S.KNOBS["d"].reference == 10


# -- sweeps -------------------------------------------------------------------------

def errors(steps):
    return [s.error.flip for s in steps if not s.reference]


def test_shadow_rays_sweep_falls_towards_the_reference():
    base = RenderOptions(size=(24, 24))
    steps = S.sweep(job("room.lua"), S.KNOBS["s"], base)
    assert [s.level for s in steps] == [0, 1, 2, 3, 5, 10]
    assert steps[-1].reference and steps[-1].error == S.ImageError(0.0, 0.0, 0.0)
    e = errors(steps)
    assert all(x > 0 for x in e)
    assert e[0] > e[1] > e[-1]  # unshadowed, one ray, 5x5 against 10x10
    assert [s.rays for s in steps] == sorted(s.rays for s in steps)
    assert all(s.seconds > 0 for s in steps)


def test_depth_sweep_falls_towards_the_reference():
    steps = S.sweep(job("mirrors.lua"), S.KNOBS["d"], RenderOptions(size=(24, 16)))
    e = errors(steps)
    assert e[0] > e[1] > e[2] and e[0] > 5 * e[-1]
    rays = [s.rays for s in steps]
    assert rays == sorted(rays) and rays[0] < rays[1]


def test_antialiasing_sweep_keeps_the_fixed_settings_and_falls():
    reported = []
    base = RenderOptions(size=(16, 16), depth=2)
    steps = S.sweep(job("mirrors.lua"), S.KNOBS["a"], base,
                    report=lambda step, image: reported.append((step, image.shape, image.dtype)))
    assert reported == [(step, (16, 16, 3), np.uint8) for step in steps]
    e = errors(steps)
    assert e[0] > e[2] > e[3] > 0
    # 4^level camera rays, and the shadow and reflected rays -d 2 adds to them
    assert steps[0].rays > 16 * 16 and 200 * steps[0].rays < steps[-1].rays < 300 * steps[0].rays


# -- the command line ---------------------------------------------------------------

@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_sweep_prints_a_table_and_writes_json_and_a_plot(in_tmp):
    old = Image.new("RGB", (3, 3))
    old.save(in_tmp / "cost.png")
    code, out, err = run_cli("sweep", SCENES / "room.lua", "--size", "16x16", "-k", "s",
                             "--plot", "cost.png", "--json", "cost.json", "--images", "levels")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert "Sweeping" in lines[0] and "(16x16)" in lines[0] and "-a 0 -d 0 -s 1" in lines[0]
    assert any(line.startswith("-s: shadow rays per area light; reference -s 10") for line in lines)
    assert sum(line.lstrip().startswith("-s ") for line in lines) == 6
    assert "reference" in [line for line in lines if line.lstrip().startswith("-s 10")][0]
    data = json.loads((in_tmp / "cost.json").read_text())
    assert [s["level"] for s in data["sweeps"]["s"]] == [0, 1, 2, 3, 5, 10]
    assert data["size"] == [16, 16] and data["base"]["shadow_grid"] == 1
    with Image.open(in_tmp / "cost.png") as plot:  # the old file replaced by the plot
        assert plot.format == "PNG" and plot.size == (700, 450)
    assert sorted(p.name for p in in_tmp.iterdir()) == ["cost.json", "cost.png", "levels"]
    pictures = {p.name: np.asarray(Image.open(p)) for p in (in_tmp / "levels").iterdir()}
    assert sorted(pictures) == [f"room-s{k}.png" for k in (0, 1, 10, 2, 3, 5)]
    unshadowed, reference = pictures["room-s0.png"], pictures["room-s10.png"]
    assert unshadowed.shape == (16, 16, 3) and (unshadowed != reference).any()
    rmse = data["sweeps"]["s"][0]["error"]["rmse"]  # the error of the picture written
    assert rmse == pytest.approx(np.sqrt(np.mean(((unshadowed / 255.0) - reference / 255.0) ** 2)))


def test_a_knob_the_scene_does_not_call_for_is_named_and_skipped(in_tmp):
    code, out, err = run_cli("sweep", SCENES / "room.lua", "--size", "8x8", "-k", "d", "-k", "a")
    assert code == 0, err
    assert "-d is not swept: no material reflects or refracts in this scene" in out
    assert "-d: " not in out and "-a: anti-aliasing" in out


def test_quiet_sweep_prints_nothing(in_tmp):
    scene = write_scene(in_tmp, SPHERE_SCENE)
    assert run_cli("sweep", scene, "-q", "-k", "a") == (0, "", "")


def test_sweep_errors_are_one_line(in_tmp):
    code, out, err = run_cli("sweep", in_tmp / "missing.lua")
    assert code == 1 and err == f"rtpy: error: {in_tmp / 'missing.lua'}: scene file not found\n"
    code, out, err = run_cli("sweep", SCENES / "room.lua", "-k", "x")
    assert code == 2 and len(err.splitlines()) == 1 and "invalid choice: 'x'" in err
    scene = write_scene(in_tmp, "x = 1\n", "empty.lua")
    code, out, err = run_cli("sweep", scene)
    assert code == 1 and err.startswith(f"rtpy: error: {scene}") and "never calls gr.render" in err


def test_a_missing_library_is_named_before_anything_renders(in_tmp, monkeypatch):
    import importlib.util
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else find_spec(name, *a))
    code, out, err = run_cli("sweep", in_tmp / "not-even-a-scene.lua", "--plot", "p.png")
    assert code == 1 and out == ""
    assert err == ("rtpy: error: rtpy sweep needs matplotlib, which is not installed: "
                   "pip install 'rtpy[sweep]' (or: pip install matplotlib)\n")
