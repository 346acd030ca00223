"""Visible fractions from shadow rays, against the dense reference they replace."""
import numpy as np
from hypothesis import given, settings, strategies as st

from rtpy.shading.lights import visible_fraction


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(0, 30),
       counts=st.lists(st.sampled_from([0, 1, 4, 9]), min_size=1, max_size=4))
def test_visible_fraction_is_the_share_of_each_lights_samples_that_reach_it(seed, n, counts):
    # some samples are never cast (behind the surface: blocked), the rest blocked or not,
    # in any order (they come light by light); a light of no samples (-s 0) is seen
    rng = np.random.default_rng(seed)
    counts = np.array(counts, np.int64)
    per_surface = int(counts.sum())
    cast = rng.random(n * per_surface) < 0.8
    index = rng.permutation(np.flatnonzero(cast))
    occluded = rng.random(index.size) < 0.5
    dense = np.zeros(n * per_surface)
    dense[index] = ~occluded
    dense = dense.reshape(n, per_surface)
    first = np.concatenate([[0], np.cumsum(counts)])
    want = np.ones((n, counts.size))
    for k, c in enumerate(counts):
        if c:
            want[:, k] = dense[:, first[k]:first[k + 1]].mean(axis=1)
    np.testing.assert_array_equal(visible_fraction(n, index, occluded, counts), want)
