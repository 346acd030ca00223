"""The Sturm count of tests/exact_roots.py, on polynomials built from their roots."""
from fractions import Fraction

from hypothesis import assume, given, settings, strategies as st

from tests.exact_roots import real_roots_in

rationals = st.builds(Fraction, st.integers(-10 ** 6, 10 ** 6), st.integers(1, 10 ** 4))


def expand(factors):
    """The product of polynomials (coefficients highest degree first)."""
    p = [Fraction(1)]
    for f in factors:
        q = [Fraction(0)] * (len(p) + len(f) - 1)
        for i, a in enumerate(p):
            for j, b in enumerate(f):
                q[i + j] += a * b
        p = q
    return p


@settings(max_examples=300, deadline=None)
@given(roots=st.lists(rationals, min_size=1, max_size=4), repeat=st.integers(0, 3),
       complex_pair=st.none() | st.tuples(rationals, rationals.filter(lambda c: c != 0)),
       scale=rationals.filter(lambda c: c != 0), a=rationals, width=rationals)
def test_counts_the_distinct_real_roots_in_a_half_open_range(roots, repeat, complex_pair,
                                                             scale, a, width):
    b = a + abs(width) + Fraction(1, 10 ** 9)
    assume(a not in roots)
    roots = roots + roots[:repeat]  # multiple roots count once
    factors = [[scale]] + [[Fraction(1), -x] for x in roots]
    if complex_pair is not None:  # (t - u)² + v², no real root
        u, v = complex_pair
        factors.append([Fraction(1), -2 * u, u * u + v * v])
    assert real_roots_in(expand(factors), a, b) == len({x for x in roots if a < x <= b})


def test_roots_a_hair_apart_are_told_apart():
    e = Fraction(1, 2 ** 200)
    p = expand([[1, -1], [1, -(1 + e)], [1, 2]])
    assert real_roots_in(p, 0, 1 + e) == 2
    assert real_roots_in(p, 0, 1 + e / 2) == 1
    assert real_roots_in(p, -3, 1 + e / 2) == 2
