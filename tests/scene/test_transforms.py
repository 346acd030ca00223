"""The transform matrices and their composition in each era (SPEC.md)."""
import numpy as np
import pytest

from rtpy.scene import transforms as tf


def test_translation():
    np.testing.assert_array_equal(tf.translation(1, 2, 3) @ [1, 1, 1, 1], [2, 3, 4, 1])
    np.testing.assert_array_equal(tf.translation(1, 2, 3) @ [1, 1, 1, 0], [1, 1, 1, 0])  # directions


def test_scaling():
    np.testing.assert_array_equal(tf.scaling(2, 3, -4) @ [1, 1, 1, 1], [2, 3, -4, 1])


@pytest.mark.parametrize("axis, v, expected", [
    ("x", [0, 1, 0], [0, 0, 1]),
    ("y", [0, 0, 1], [1, 0, 0]),
    ("z", [1, 0, 0], [0, 1, 0]),
    ("X", [0, 1, 0], [0, 0, 1]),
    ("Y", [0, 0, 1], [1, 0, 0]),
    ("Z", [1, 0, 0], [0, 1, 0]),
])
def test_rotation_is_right_handed_about_each_axis(axis, v, expected):
    np.testing.assert_allclose(tf.rotation(axis, 90) @ [*v, 0], [*expected, 0], atol=1e-15)


def test_rotation_is_orthonormal_in_degrees():
    r = tf.rotation("y", 37)[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1)
    np.testing.assert_allclose(tf.rotation("y", 360), np.eye(4), atol=1e-15)


def test_compose_2005_puts_each_new_transform_on_the_right():
    t, s, r = tf.translation(1, 2, 3), tf.scaling(2, 2, 2), tf.rotation("z", 30)
    np.testing.assert_allclose(tf.compose([t, s, r], tf.OLD_ERA), t @ s @ r)


def test_compose_2015_puts_each_new_transform_on_the_left():
    t, s, r = tf.translation(1, 2, 3), tf.scaling(2, 2, 2), tf.rotation("z", 30)
    np.testing.assert_allclose(tf.compose([t, s, r], tf.MODERN_ERA), r @ s @ t)


def test_reversed_calls_agree_across_eras():
    ops = [tf.translation(1, 2, 3), tf.rotation("x", 45), tf.scaling(1, 2, 3)]
    np.testing.assert_allclose(tf.compose(ops, tf.OLD_ERA), tf.compose(ops[::-1], tf.MODERN_ERA))


def test_compose_of_nothing_is_identity():
    for era in (tf.OLD_ERA, tf.MODERN_ERA):
        np.testing.assert_array_equal(tf.compose([], era), np.eye(4))
