"""render/loop.py: a band of many camera rays is traced in several waves, with the same
picture and rays as in one."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st
from PIL import Image

from rtpy.lua.runtime import load_scene
from rtpy.render import loop
from rtpy.render.film import to_8bit
from rtpy.render.options import RenderOptions

SCENES = Path(__file__).resolve().parents[2] / "scenes"


@given(row0=st.integers(0, 50), rows=st.integers(1, 60), rays_per_row=st.integers(1, 3000),
       limit=st.integers(1, 5000))
def test_waves_cover_the_band_in_order_and_keep_to_the_limit(row0, rows, rays_per_row, limit):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(loop, "MAX_WAVE_RAYS", limit)
        waves = loop.wave_rows(row0, row0 + rows, rays_per_row)
    assert waves[0][0] == row0 and sum(n for _, n in waves) == rows
    assert all(a + n == b for (a, n), (b, _) in zip(waves, waves[1:]))
    assert all(n >= 1 and (n * rays_per_row <= limit or n == 1) for _, n in waves)
    assert len(waves) == -(-rows // max(1, limit // rays_per_row))  # no more waves than needed


def test_a_band_split_into_waves_renders_the_same_picture(monkeypatch, tmp_path):
    job = load_scene(SCENES / "glass-area-light.lua", echo=lambda *a: None)[0]
    options = RenderOptions(size=(24, 60), antialias=1, depth=3, shadow_grid=2)  # bands of 3 rows
    one_image, one_stats = loop.render(job, options)
    calls = []
    generate = loop.generate_camera_rays
    monkeypatch.setattr(loop, "generate_camera_rays",
                        lambda *a: calls.append(a[4]) or generate(*a))
    monkeypatch.setattr(loop, "MAX_WAVE_RAYS", 200)  # 2 rows of 24 pixels of 4 samples
    image, stats = loop.render(job, options, tmp_path / "waves.png")
    assert calls == [2, 1] * 20  # each band of 3 rows in two waves
    np.testing.assert_array_equal(image, one_image)
    with Image.open(tmp_path / "waves.png") as png:  # every band's rows written once, in order
        np.testing.assert_array_equal(np.asarray(png), to_8bit(one_image))
    # the rays are the same; box and primitive tests may not be, since rays are tested
    # four at a time and a wave's edge can regroup them (docs/rendering.md, "The loop")
    for name in ("primary_rays", "shadow_rays", "reflected_rays", "refracted_rays", "wave_rays"):
        assert getattr(stats, name) == getattr(one_stats, name), name


# what each feature scene is for (a scene not named here calls only for shadows)
CALLS_FOR = {"textures": {"apply_textures"}, "csg": {"spawn_reflected_rays", "spawn_refracted_rays"},
             "glass": {"spawn_reflected_rays", "spawn_refracted_rays"},
             "glass-area-light": {"spawn_reflected_rays", "spawn_refracted_rays"},
             "mirrors": {"spawn_reflected_rays"}, "three-spheres": {"spawn_reflected_rays"}}


@pytest.mark.parametrize("scene", sorted(SCENES.glob("*.lua")), ids=lambda p: p.stem)
def test_every_scene_renders_finite_with_the_stages_it_calls_for(scene):
    """Each scene of scenes/ doubles as a test: small, with -d 2, every pixel is finite,
    the optional stages that ran are exactly those its features call for, and those are
    what the scene is for (CALLS_FOR)."""
    job = load_scene(scene, echo=lambda *a: None)[0]
    image, stats = loop.render(job, RenderOptions(size=(20, 14), depth=2))
    assert np.isfinite(image).all() and image.std() > 0.01
    world = loop.build_world(job)
    f = world.features
    expected = {"cast_shadow_rays": f.n_lights > 0, "apply_textures": f.has_textures,
                "spawn_refracted_rays": f.has_refraction,
                "spawn_reflected_rays": f.has_reflection or f.has_refraction}
    ran = set(stats.stages_ran)
    assert {name for name, wanted in expected.items() if wanted} == ran & set(expected)
    assert ran & set(expected) == CALLS_FOR.get(scene.stem, set()) | {"cast_shadow_rays"}
