"""Every A4 course scene of both eras renders, and the two eras' copies of the
same scene agree (SPEC.md: the transform order is detected from the script)."""
import shutil
from pathlib import Path

import numpy as np
import pytest

from rtpy.cli import main
from rtpy.lua.runtime import load_scene
from rtpy.render.loop import render
from rtpy.render.options import RenderOptions

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus" / "a4"
OLD = CORPUS / "kkevinchou__CS488-A4"
MODERN = CORPUS / "mismayil__cs488"
pytestmark = pytest.mark.skipif(not CORPUS.is_dir(), reason=f"course corpus not found at {CORPUS}")

PAIRS = ["simple", "nonhier", "hier", "instance", "simple-cows", "macho-cows"]
SCENES = [OLD / f"{n}.lua" for n in PAIRS] + [MODERN / f"{n}.lua" for n in PAIRS + ["nonhier2"]]
SIZE = (48, 48)


def quiet(*_):
    pass


def image_of(path: Path, size=SIZE) -> np.ndarray:
    return render(load_scene(path, echo=quiet)[0], RenderOptions(size=size))[0]


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name[:4]}-{p.stem}")
def test_corpus_scene_renders_through_the_cli(scene, tmp_path, capsys):
    out = tmp_path / "out.png"
    assert main(["render", str(scene), "--size", "32x32", "-o", str(out)]) == 0
    report = capsys.readouterr().out
    assert "Transform order:" in report and "Primary rays:                1,024" in report
    from PIL import Image
    pixels = np.asarray(Image.open(out))
    assert pixels.shape == (32, 32, 3)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 20  # a picture, not a flat fill


@pytest.mark.parametrize("name", [n for n in PAIRS if n != "simple-cows"])
def test_both_eras_render_the_same_picture(name):
    old, modern = image_of(OLD / f"{name}.lua"), image_of(MODERN / f"{name}.lua")
    assert np.isfinite(old).all()
    assert np.abs(old - modern).mean() < 0.1 / 255


def test_simple_cows_copies_differ_only_by_the_modern_arch_posts(tmp_path):
    """The 2015 copy of simple-cows calls translate before scale on the arch posts
    p1 and p2 (its other nodes were reordered for the new convention, these were
    not), so its posts really are elsewhere. Reordering those two calls in a copy
    gives the 2005 picture back."""
    old, modern = image_of(OLD / "simple-cows.lua"), image_of(MODERN / "simple-cows.lua")
    assert np.abs(old - modern).mean() > 1 / 255
    text = (MODERN / "simple-cows.lua").read_text()
    for post, x in (("p1", "-2.4"), ("p2", "1.6")):
        wrong = f"{post}:translate({x}, 0, -0.4)\n{post}:scale(0.8, 4, 0.8)"
        assert wrong in text
        text = text.replace(wrong, f"{post}:scale(0.8, 4, 0.8)\n{post}:translate({x}, 0, -0.4)")
    for resource in ("plane.obj", "buckyball.obj"):
        shutil.copy(MODERN / resource, tmp_path)
    fixed = tmp_path / "simple-cows.lua"
    fixed.write_text(text)
    assert np.abs(old - image_of(fixed)).mean() < 0.1 / 255
