"""Watertight ray/triangle intersection (Woop, Benthin, Wald, JCGT 2(1), 2013), float64.

Lua: triangles come from `gr.mesh(name, vertices, faces)`; every face is split into
triangles (a, b, c) and meets the ray  r(t) = o + t d.

The math, in four steps (docs/triangle.md walks through it with pictures in words):

1. Translate: A = a - o, B = b - o, C = c - o, so the ray starts at the origin.
2. Permute: kz = argmax |d_i|, kx = kz+1, ky = kx+1 (mod 3); if d_kz < 0 swap kx and ky
   so the winding (and hence the sign of the edge functions) is preserved. Now the ray
   runs mostly along +z of the permuted frame.
3. Shear: Sx = d_kx/d_kz, Sy = d_ky/d_kz, Sz = 1/d_kz maps d to (0, 0, 1):
       P'x = P_kx - Sx P_kz,   P'y = P_ky - Sy P_kz,   P'z = Sz P_kz.
   The ray is now the +z axis and the hit test is a 2-D point-in-triangle test at (0, 0).
4. Edge functions (twice the signed areas of the sub-triangles seen from (0, 0)):
       U = C'x B'y - C'y B'x,   V = A'x C'y - A'y C'x,   W = B'x A'y - B'y A'x.
   The ray hits iff U, V, W all have the same sign (zero allowed); det = U + V + W != 0.
   Then  t = (U A'z + V B'z + W C'z) / det  and the barycentrics of b and c are
   b1 = V / det, b2 = W / det.

Why it is watertight: two triangles sharing the edge (p, q) transform p and q with the
*same* floating-point operations, so they compute the *same* edge function for that edge
with opposite sign. A ray exactly on the edge gets 0 from both and is accepted by both
(never by neither); a ray just off it is accepted by exactly one.

A computed edge function of exactly 0 may be a rounded tiny value; in float64 there is
no wider type to fall back to (the paper falls back from float32 to double), so we
recompute it exactly with Dekker's error-free TwoProduct: fl(ab) = fl(cd) implies
ab - cd = err(ab) - err(cd), whose sign the subtraction gets right.

Zero-area triangles (cross product exactly 0) are rejected up front (pbrt-v4), so a
collinear triangle never hits and never divides 0 by 0. Hits must satisfy
deltaT < t < t_max, where deltaT is pbrt-v4's conservative bound on the rounding error
of t (Pharr et al., PBR 4e §6.8.4), so a ray that starts on the triangle does not hit it.
"""
import math
import numpy as np

from rtpy.jit import inline_scalar, scalar

INF = math.inf
U_ROUND = 2.0 ** -53
_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp's splitter for Dekker's TwoProduct


@scalar
def gamma(n):
    """pbrt's gamma_n = n u / (1 - n u): bound on the relative error of n roundings."""
    return n * U_ROUND / (1.0 - n * U_ROUND)


@scalar
def _two_product_err(a, b):
    """Exact rounding error e of p = fl(a b): a b = p + e (Dekker, no FMA needed)."""
    p = a * b
    ca = _SPLIT * a
    ah = ca - (ca - a)
    al = a - ah
    cb = _SPLIT * b
    bh = cb - (cb - b)
    bl = b - bh
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl


@scalar
def _exact_difference(a, b, c, d):
    """a b - c d when fl(a b) == fl(c d): the difference of the rounding errors."""
    return _two_product_err(a, b) - _two_product_err(c, d)


@scalar
def difference_of_products(a, b, c, d):
    """a b - c d with the correct sign even when fl(a b) == fl(c d)."""
    r = a * b - c * d
    if r == 0.0:
        r = _exact_difference(a, b, c, d)
    return r


@scalar
def ray_shear(dx, dy, dz):
    """Per-ray constants of the watertight test: (kx, ky, kz, Sx, Sy, Sz)."""
    ax = abs(dx)
    ay = abs(dy)
    az = abs(dz)
    if ax > ay and ax > az:
        kz = 0
        dkz = dx
    elif ay > az:
        kz = 1
        dkz = dy
    else:
        kz = 2
        dkz = dz
    kx = kz + 1 if kz < 2 else 0
    ky = kx + 1 if kx < 2 else 0
    if dkz < 0.0:
        kx, ky = ky, kx
    dkx = _pick(dx, dy, dz, kx)
    dky = _pick(dx, dy, dz, ky)
    sz = np.float64(1.0) / dkz  # d = 0: inf (no exception without the JIT either)
    return kx, ky, kz, dkx * sz, dky * sz, sz


@scalar
def _pick(x, y, z, k):
    if k == 0:
        return x
    if k == 1:
        return y
    return z


@scalar
def t_error_bound(inv_det, e0, e1, e2, axs, ays, azs, bxs, bys, bzs, cxs, cys, czs):
    """pbrt-v4's bound δt on the rounding error of the computed t (a hit needs t > δt)."""
    max_zt = max(abs(azs), abs(bzs), abs(czs))
    delta_z = gamma(3) * max_zt
    max_xt = max(abs(axs), abs(bxs), abs(cxs))
    max_yt = max(abs(ays), abs(bys), abs(cys))
    delta_x = gamma(5) * (max_xt + max_zt)
    delta_y = gamma(5) * (max_yt + max_zt)
    delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt)
    max_e = max(abs(e0), abs(e1), abs(e2))
    return 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * abs(inv_det)


@inline_scalar
def watertight_core(ax, ay, az, bx, by, bz, cx, cy, cz, sx, sy, sz, t_max):
    """The 2-D part of the test on permuted, translated vertices (a_kx - o_kx, ...).

    Returns (t, b1, b2, δt), t = inf on a miss; δt bounds the rounding error of t
    (the BVH walks cull boxes at the closest t plus its δt: docs/bvh.md, "Ties").
    Shared by `intersect_triangle` and the mesh traversal kernels, which permute once
    per ray instead of once per triangle.
    """
    # shear x, y
    axs = ax - sx * az
    ays = ay - sy * az
    bxs = bx - sx * bz
    bys = by - sy * bz
    cxs = cx - sx * cz
    cys = cy - sy * cz
    # edge functions; an exact 0 is re-done exactly (rare, out of line)
    e0 = cxs * bys - cys * bxs  # U: weight of a
    e1 = axs * cys - ays * cxs  # V: weight of b
    e2 = bxs * ays - bys * axs  # W: weight of c
    # (bitwise | and & on the comparisons: one branch instead of six hard-to-predict ones)
    if (e0 == 0.0) | (e1 == 0.0) | (e2 == 0.0):
        e0 = difference_of_products(cxs, bys, cys, bxs)
        e1 = difference_of_products(axs, cys, ays, cxs)
        e2 = difference_of_products(bxs, ays, bys, axs)
    if ((e0 < 0.0) | (e1 < 0.0) | (e2 < 0.0)) & ((e0 > 0.0) | (e1 > 0.0) | (e2 > 0.0)):
        return INF, 0.0, 0.0, 0.0
    det = e0 + e1 + e2
    if not (det > 0.0 or det < 0.0):  # 0 or NaN
        return INF, 0.0, 0.0, 0.0
    # scaled hit distance
    azs = sz * az
    bzs = sz * bz
    czs = sz * cz
    tsc = e0 * azs + e1 * bzs + e2 * czs
    if det < 0.0:
        if tsc >= 0.0 or tsc <= t_max * det:
            return INF, 0.0, 0.0, 0.0
    else:
        if tsc <= 0.0 or tsc >= t_max * det:
            return INF, 0.0, 0.0, 0.0
    inv_det = 1.0 / det
    t = tsc * inv_det
    dt = t_error_bound(inv_det, e0, e1, e2, axs, ays, azs, bxs, bys, bzs, cxs, cys, czs)
    if not t > dt:  # (pbrt-v4's conservative t > 0)
        return INF, 0.0, 0.0, 0.0
    return t, e1 * inv_det, e2 * inv_det, dt


@scalar
def triangle_is_degenerate(ax, ay, az, bx, by, bz, cx, cy, cz):
    """True if the cross product (b - a) x (c - a) is exactly zero (zero area)."""
    ux = bx - ax
    uy = by - ay
    uz = bz - az
    vx = cx - ax
    vy = cy - ay
    vz = cz - az
    nx = uy * vz - uz * vy
    ny = uz * vx - ux * vz
    nz = ux * vy - uy * vx
    return nx == 0.0 and ny == 0.0 and nz == 0.0


@scalar
def intersect_triangle(ox, oy, oz, dx, dy, dz, t_max, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Watertight ray/triangle test. Returns (t, b1, b2); t = inf on a miss.

    A hit has 0 < t < t_max; b1, b2 are the barycentric weights of b and c, so the hit
    point is (1 - b1 - b2) a + b1 b + b2 c. Scalars in, scalars out, no allocation.
    """
    if triangle_is_degenerate(ax, ay, az, bx, by, bz, cx, cy, cz):
        return INF, 0.0, 0.0
    kx, ky, kz, sx, sy, sz = ray_shear(dx, dy, dz)
    okx = _pick(ox, oy, oz, kx)
    oky = _pick(ox, oy, oz, ky)
    okz = _pick(ox, oy, oz, kz)
    t, b1, b2, _ = watertight_core(
        _pick(ax, ay, az, kx) - okx, _pick(ax, ay, az, ky) - oky, _pick(ax, ay, az, kz) - okz,
        _pick(bx, by, bz, kx) - okx, _pick(bx, by, bz, ky) - oky, _pick(bx, by, bz, kz) - okz,
        _pick(cx, cy, cz, kx) - okx, _pick(cx, cy, cz, ky) - oky, _pick(cx, cy, cz, kz) - okz,
        sx, sy, sz, t_max)
    return t, b1, b2
