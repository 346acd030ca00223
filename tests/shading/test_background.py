"""The sky: the gradient at heights that reach its clamps, and how misses add it."""
import numpy as np
import pytest

from rtpy.shading.background import GROUND, HORIZON, ZENITH, add_background, sky


@pytest.mark.parametrize("dy, s, far", [(1.0, 1.0, ZENITH), (0.25, 0.25, ZENITH), (0.0, 0.0, ZENITH),
                                        (-0.0, 0.0, ZENITH), (-0.2, 0.4, GROUND),
                                        (-0.5, 1.0, GROUND), (-0.9, 1.0, GROUND)])
def test_sky_runs_from_horizon_to_zenith_above_and_to_ground_at_twice_the_slope_below(dy, s, far):
    want = (1 - s) * np.array(HORIZON) + s * np.array(far)
    np.testing.assert_allclose(sky(dy), want, rtol=1e-15, atol=1e-15)


def test_misses_add_the_sky_times_their_weight_to_their_slot_and_hits_add_nothing():
    direction = np.array([(0, 1.0, 0), (0, -1.0, 0), (1.0, 0, 0), (0, 0.6, 0.8)])
    inst = np.array([-1, -1, 3, -1], np.int32)
    slot = np.array([0, 1, 1, 1])  # rays 1 and 3 share a slot (as a mirror's two children)
    weight = np.array([(0.5, 1, 2), (1, 1, 1), (9, 9, 9), (0.1, 0.2, 0.3)])
    radiance = np.full((2, 3), 0.25)
    add_background(radiance, slot, weight, direction, inst)
    expected = np.full((2, 3), 0.25)
    expected[0] += weight[0] * np.array(ZENITH)
    expected[1] += weight[1] * np.array(GROUND) + weight[3] * (0.4 * np.array(HORIZON) + 0.6 * np.array(ZENITH))
    np.testing.assert_allclose(radiance, expected, rtol=1e-14)
