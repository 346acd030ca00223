"""How many real roots a polynomial with rational coefficients has in an interval,
exactly: Sturm's theorem in fractions. A reference with no root finder and no
precision to choose, for tests that ask only whether the exact line crosses a surface
within some range (a root finder's cost and its clusters are then not needed)."""
from fractions import Fraction


def _remainder(a, b):
    """a mod b (coefficients highest degree first, b[0] != 0), leading zeros dropped."""
    a = list(a)
    while len(a) >= len(b):
        q = a[0] / b[0]
        for i in range(1, len(b)):
            a[i] -= q * b[i]
        a.pop(0)
    while a and a[0] == 0:
        a.pop(0)
    return a


def sturm_sequence(p):
    """p, p', and the negated remainders down to the last nonzero one."""
    p = [Fraction(c) for c in p]
    while p and p[0] == 0:
        p.pop(0)
    n = len(p) - 1
    seq = [p, [c * (n - i) for i, c in enumerate(p[:-1])]]
    while len(seq[-1]) > 1:
        r = _remainder(seq[-2], seq[-1])
        if not r:
            break
        seq.append([-c for c in r])
    return seq


def _sign_changes(seq, x):
    signs = []
    for s in seq:
        v = Fraction(0)
        for c in s:
            v = v * x + c
        if v != 0:
            signs.append(v > 0)
    return sum(a != b for a, b in zip(signs, signs[1:]))


def real_roots_in(p, a, b) -> int:
    """The number of distinct real roots of p in (a, b], a < b, exactly (a and b
    rational; a must not be a root)."""
    seq = sturm_sequence(p)
    return _sign_changes(seq, Fraction(a)) - _sign_changes(seq, Fraction(b))
