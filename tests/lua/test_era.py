"""Telling the two course eras apart, and composing transforms in each era's order."""
import numpy as np
import pytest

from rtpy.lua.runtime import load_scene
from rtpy.scene import transforms as tf

from ..conftest import MODERN, OLD, needs_corpus, run_scene

DEFAULT_REASON = "no era-specific call seen; the 2015+ order is the default"
# scenes with transforms that exist in both eras of the corpus
PAIRS = ["hier", "instance", "macho-cows", "nonhier", "simple-cows"]


def load(path, **kw):
    return load_scene(path, echo=lambda *a: None, **kw)


# -- the corpus ---------------------------------------------------------------------------

@needs_corpus
@pytest.mark.parametrize("name", PAIRS)
def test_corpus_2005_scene_is_detected_as_2005(name):
    jobs = load(OLD / f"{name}.lua")
    assert {j.era for j in jobs} == {"2005"}
    reason = jobs[0].era_reason
    assert reason.startswith("gr.mesh with Lua tables of vertices and faces at ")
    # where: the scene itself, or (nonhier) the module it requires
    assert str(OLD) in reason and ".lua:" in reason


@needs_corpus
def test_corpus_2005_evidence_in_a_module_names_the_module():
    reason = load(OLD / "nonhier.lua")[0].era_reason
    assert reason == f"gr.mesh with Lua tables of vertices and faces at {OLD / 'smstdodeca.lua'}:3"


@needs_corpus
@pytest.mark.parametrize("name", PAIRS + ["nonhier2"])
def test_corpus_2015_scene_is_detected_as_2015(name):
    jobs = load(MODERN / f"{name}.lua")
    assert {j.era for j in jobs} == {"2015"}
    assert jobs[0].era_reason.startswith(f"gr.mesh with an OBJ file name at {MODERN / name}.lua:")


@needs_corpus
@pytest.mark.parametrize("folder", [OLD, MODERN], ids=["2005", "2015"])
def test_corpus_simple_has_no_transforms_so_either_era_is_right(folder):
    job = load(folder / "simple.lua")[0]
    assert (job.era, job.era_reason) == ("2015", DEFAULT_REASON)
    forced = load(folder / "simple.lua", era="2005")[0]
    for a, b in zip(job.instances, forced.instances):
        np.testing.assert_array_equal(a.world_from_object, b.world_from_object)


@needs_corpus
@pytest.mark.parametrize("name", ["hier", "instance", "macho-cows", "nonhier"])
def test_corpus_pairs_place_every_primitive_the_same(name):
    old, new = load(OLD / f"{name}.lua")[0], load(MODERN / f"{name}.lua")[0]
    assert len(old.instances) == len(new.instances)
    for a, b in zip(old.instances, new.instances):
        assert a.primitive == b.primitive
        np.testing.assert_allclose(a.world_from_object, b.world_from_object, atol=1e-12)


@needs_corpus
def test_corpus_simple_cows_pairs_differ_only_in_the_arch_pillars():
    """The modern simple-cows.lua kept the old call order for the pillars p1 and p2
    (translate then scale), so in the 2015 order their offsets are scaled by 0.8:
    a mistake in that copy, not in rtpy. Everything else is placed the same."""
    old, new = load(OLD / "simple-cows.lua")[0], load(MODERN / "simple-cows.lua")[0]
    assert len(old.instances) == len(new.instances) == 41
    differ = set()
    for a, b in zip(old.instances, new.instances):
        assert a.name == b.name
        if not np.allclose(a.world_from_object, b.world_from_object, atol=1e-12):
            differ.add(a.name)
    assert differ == {"p1", "p2"}


@needs_corpus
def test_era_option_overrides_the_corpus_evidence():
    job = load(MODERN / "hier.lua", era="2005")[0]
    assert (job.era, job.era_reason) == ("2005", "forced by --era")
    detected = load(MODERN / "hier.lua")[0]
    assert any(not np.allclose(a.world_from_object, b.world_from_object)
               for a, b in zip(job.instances, detected.instances))


# -- small scripts ---------------------------------------------------------------------------

def test_transform_free_script_defaults_to_2015(tmp_path):
    jobs, _ = run_scene(tmp_path, "s = gr.sphere('s')\n")
    assert (jobs[0].era, jobs[0].era_reason) == ("2015", DEFAULT_REASON)


def test_unpack_marks_2005(tmp_path):
    jobs, _ = run_scene(tmp_path, "\nlocal x = unpack({1, 2})\n")
    assert (jobs[0].era, jobs[0].era_reason) == ("2005", f"unpack() at {tmp_path / 'scene.lua'}:2")


def test_string_gfind_marks_2005(tmp_path):
    jobs, _ = run_scene(tmp_path, "for w in string.gfind('a b', '%a') do end\n")
    assert (jobs[0].era, jobs[0].era_reason) == ("2005", f"string.gfind() at {tmp_path / 'scene.lua'}:1")


def test_table_unpack_marks_2015(tmp_path):
    jobs, _ = run_scene(tmp_path, "local x = table.unpack({1, 2})\n")
    assert (jobs[0].era, jobs[0].era_reason) == ("2015", f"table.unpack() at {tmp_path / 'scene.lua'}:1")


def test_obj_mesh_marks_2015(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    jobs, _ = run_scene(tmp_path, "m = gr.mesh('m', 'tri.obj')\n")
    assert jobs[0].era == "2015"
    assert jobs[0].era_reason == f"gr.mesh with an OBJ file name at {tmp_path / 'scene.lua'}:1"


def test_mesh_form_outweighs_lua_version_names(tmp_path):
    text = ("local a = table.unpack({1})\n"
            "m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}})\n")
    jobs, _ = run_scene(tmp_path, text)
    assert jobs[0].era == "2005"
    assert jobs[0].era_reason == (f"gr.mesh with Lua tables of vertices and faces at "
                                  f"{tmp_path / 'scene.lua'}:2")


def test_conflicting_evidence_is_mentioned(tmp_path):
    jobs, _ = run_scene(tmp_path, "local a = unpack({1})\nlocal b = table.unpack({1})\n")
    assert jobs[0].era == "2005"
    assert jobs[0].era_reason == (f"unpack() at {tmp_path / 'scene.lua'}:1 "
                                  "(other evidence pointed to 2015)")


@pytest.mark.parametrize("era", ["2005", "2015"])
def test_era_argument_overrides_detection(tmp_path, era):
    jobs, _ = run_scene(tmp_path, "local a = unpack({1})\n", era=era)
    assert (jobs[0].era, jobs[0].era_reason) == (era, "forced by --era")


# -- composition order -----------------------------------------------------------------------

def one_sphere(ops, marker):
    """A script placing one unit sphere with `ops` (call order), plus era evidence."""
    lines = [marker, "s = gr.sphere('s')"] + [f"s:{op}" for op in ops]
    return "\n".join(lines) + "\n" + (
        "gr.render(s, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n")


OLD_MARK, NEW_MARK = "local _ = unpack({0})", "local _ = table.unpack({0})"


def world(tmp_path, text, **kw):
    jobs, _ = run_scene(tmp_path, text, render=False, **kw)
    (instance,) = jobs[0].instances
    return jobs[0].era, instance.world_from_object


def test_translate_then_scale_in_2005_equals_scale_then_translate_in_2015(tmp_path):
    era_old, m_old = world(tmp_path, one_sphere(["translate(1, 2, 3)", "scale(2, 3, 4)"], OLD_MARK))
    era_new, m_new = world(tmp_path, one_sphere(["scale(2, 3, 4)", "translate(1, 2, 3)"], NEW_MARK))
    assert (era_old, era_new) == ("2005", "2015")
    expected = tf.translation(1, 2, 3) @ tf.scaling(2, 3, 4)  # scale first, then move
    np.testing.assert_allclose(m_old, expected)
    np.testing.assert_allclose(m_new, expected)
    # the centre went to (1, 2, 3), not to (2, 6, 12)
    np.testing.assert_allclose(m_old[:3, 3], [1, 2, 3])


def test_same_calls_compose_differently_in_the_two_eras(tmp_path):
    ops = ["translate(1, 0, 0)", "rotate('z', 90)"]
    _, m_old = world(tmp_path, one_sphere(ops, OLD_MARK))
    _, m_new = world(tmp_path, one_sphere(ops, NEW_MARK))
    t, r = tf.translation(1, 0, 0), tf.rotation("z", 90)
    np.testing.assert_allclose(m_old, t @ r, atol=1e-15)
    np.testing.assert_allclose(m_new, r @ t, atol=1e-15)
    np.testing.assert_allclose(m_new[:3, 3], [0, 1, 0], atol=1e-15)  # the translation rotated


def test_forcing_the_era_changes_the_composition(tmp_path):
    text = one_sphere(["translate(1, 2, 3)", "scale(2, 2, 2)"], OLD_MARK)
    _, forced = world(tmp_path, text, era="2015")
    np.testing.assert_allclose(forced, tf.scaling(2, 2, 2) @ tf.translation(1, 2, 3))


def test_parent_transform_applies_after_the_child_in_both_eras(tmp_path):
    for marker in (OLD_MARK, NEW_MARK):
        text = (marker + "\np = gr.node('p')\np:translate(0, 10, 0)\n"
                "s = gr.nh_sphere('s', {1, 0, 0}, 2)\ns:scale(3, 3, 3)\np:add_child(s)\n"
                "gr.render(p, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n")
        _, m = world(tmp_path, text)
        expected = tf.translation(0, 10, 0) @ tf.scaling(3, 3, 3) @ tf.translation(1, 0, 0) @ tf.scaling(2, 2, 2)
        np.testing.assert_allclose(m, expected)
