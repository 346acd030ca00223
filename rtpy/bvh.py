"""Bounding volume hierarchies: binned-SAH build, wide flattened nodes, mesh traversal.

Lua: every `gr.mesh` gets one BVH in object space (shared by its instances); the top
level over instances reuses `build_bvh` on the instances' world bounds.

Build (docs/bvh.md, "Build"): a binary tree by binned SAH (Wald 2007), in numba.
A node over primitives P with bounds A splits along the axis and bin plane that minimise
    cost = C_trav A + C_isect (A_L N_L + A_R N_R)        (A = surface area, N = count)
and becomes a leaf when  C_isect N A  is not larger and N <= max_leaf. The binary tree
is then collapsed to a `WIDTH`-wide tree: each wide node opens its binary children,
largest area first, until it holds `WIDTH` children.

Layout (structure of arrays, one wide node = one row):
    bounds[node, k, j]   k = 0..5 is lo_x, lo_y, lo_z, hi_x, hi_y, hi_z of child j
    child[node, j]       >= 0: index of an inner node;  < 0: leaf, ~child = start << 4 | (count - 1)
                         (prims prim_order[start : start + count]); empty slots have
                         bounds lo = +inf, hi = -inf, which no ray can hit.
Traversal (docs/bvh.md, "Traversal"): a stack of (t_near, ref) entries (for single rays
one int64 key each); all children of a node are tested against the ray (robust slab
test, NUMERICS §5), the hit ones pushed sorted so the nearest is popped first; a popped
entry farther than the closest hit is skipped.
"""
from dataclasses import dataclass

import numba
import numpy as np
from llvmlite import binding as llvmlite_binding
from llvmlite import ir
from numba.extending import intrinsic

from rtpy.jit import allocating_scalar, inline_scalar, kernel, scalar, stack_array

from rtpy.shapes.triangle import _SPLIT, INF, gamma, triangle_is_degenerate, watertight_core
from rtpy.shapes.triangle import _pick as _pick3
from rtpy.shapes.triangle import ray_shear as _shear

WIDTH = 4          # children per node
MAX_LEAF = 8       # triangles per leaf at most (<= 16, the leaf encoding has 4 bits)
N_BINS = 16        # SAH bins per axis
C_TRAV = 1.0       # SAH cost of one node visit, relative to
C_ISECT = 1.0      # one primitive test
STACK_SIZE = 128   # traversal stack entries, the last a scratch slot (checked at build)
LEAF_BITS = 4
LANES = 4          # triangles per leaf packet (tested as one SIMD batch)
PACKET = 4         # rays traced together (`_packet_walk`, `_closest_lanes`, `trace_packet`)
LANE_STACKS = PACKET * STACK_SIZE  # one traversal stack per lane of `_closest_lanes`
LANE_CHUNK = 64    # rays of a batch handed to one `_closest_lanes` (a task of the batch's prange)
# Ize 2013: widen t_far by (1 + 2 gamma_3) so rounding never culls a box the ray touches
T_FAR_WIDEN = 1.0 + 2.0 * (3 * 2.0 ** -53 / (1 - 3 * 2.0 ** -53))
# Ties (docs/bvh.md, "Ties"): at equal t the lower face wins, in every walk. Boxes and
# triangles are culled only beyond the closest t so far times this (16-32 ulps), so a
# face at exactly that t is still reached when its box's entry distance rounds a few
# ulps beyond it (not when the triangle test's own error is larger: see the docs).
TIE_WIDEN = 1.0 + 2.0 ** -48
TIES_LOSE = -1  # the slot of "no hit yet": a hit at exactly t_max is not taken, ...
TIES_WIN = -2   # ... or is (the renderer: an instance before the one that set t_max)


# ---------------------------------------------------------------- records

@dataclass(frozen=True)
class BVH:
    """A flattened wide BVH over n primitives (root = node 0).

    bounds     (m, 6, WIDTH) float32   child boxes (rounded outward from float64), rows lo_x lo_y lo_z hi_x hi_y hi_z
    child      (m, WIDTH)    int32     >= 0 inner node; < 0 leaf: ~c = start << 4 | (count-1)
    prim_order (n,)          int32     leaf slot i holds primitive prim_order[i]
    depth      int                     levels of wide nodes
    """
    bounds: np.ndarray
    child: np.ndarray
    prim_order: np.ndarray
    depth: int


@dataclass(frozen=True)
class MeshBVH:
    """A triangle mesh's BVH plus its triangles in leaf order.

    bvh        BVH over the non-degenerate triangles
    tri_verts  (f, 9) float64  a_xyz, b_xyz, c_xyz of leaf slot i
    tri_index  (f,)   int32    original face index of leaf slot i
    n_faces    int             faces in the input (degenerate ones are dropped: they never hit)
    """
    bvh: BVH
    tri_verts: np.ndarray
    tri_index: np.ndarray
    n_faces: int

    @property
    def nbytes(self):
        return (self.bvh.bounds.nbytes + self.bvh.child.nbytes + self.tri_verts.nbytes
                + self.tri_index.nbytes)


@dataclass(frozen=True)
class PackedMeshes:
    """Every mesh of a scene in one set of arrays (node and leaf refs made global).

    node_bounds (M, 6, WIDTH) float32, node_child (M, WIDTH) int32,
    tri_verts (T, 9) float64, tri_index (T,) int32 (original face index within its mesh),
    node_offset (k+1,) int32 (root of mesh i = node_offset[i]),
    tri_offset (k+1,) int32 (mesh i's triangles are slots tri_offset[i] : tri_offset[i+1]).
    `arrays` is that tuple, in that order, to splat into the kernels.
    """
    node_bounds: np.ndarray
    node_child: np.ndarray
    tri_verts: np.ndarray
    tri_index: np.ndarray
    node_offset: np.ndarray
    tri_offset: np.ndarray

    @property
    def arrays(self):
        return (self.node_bounds, self.node_child, self.tri_verts, self.tri_index,
                self.node_offset, self.tri_offset)


# ---------------------------------------------------------------- build: binary SAH

@scalar
def _half_area(x0, y0, z0, x1, y1, z1):
    ex = x1 - x0
    ey = y1 - y0
    ez = z1 - z0
    if not (ex >= 0.0):  # empty box
        return 0.0
    return ex * ey + ey * ez + ez * ex


@allocating_scalar
def _build_binary(lo, hi, max_leaf, n_bins, c_trav, c_isect, block, max_depth):
    """Binned-SAH binary BVH. Node i: box (b_lo[i], b_hi[i]); count[i] > 0 is a leaf over
    order[first[i] : first[i] + count[i]], else children first[i], second[i].

    No leaf lies deeper than `max_depth` levels (the root is level 1) if halving the
    root's n primitives fits, 1 + ceil(log2 n) <= max_depth: a node whose primitives
    could not all be split in halves within that depth is split at the median centroid
    instead of by the SAH (docs/bvh.md, "Depth")."""
    n = lo.shape[0]
    order = np.arange(n).astype(np.int32)
    # boxes and centroids are permuted along with `order`, so every scan below reads
    # memory sequentially (random gathers made the 1e6 build 3x slower)
    lo = lo.copy()
    hi = hi.copy()
    cen = 0.5 * (lo + hi)
    cap = max(2 * n - 1, 1)
    b_lo = np.empty((cap, 3))
    b_hi = np.empty((cap, 3))
    first = np.zeros(cap, np.int32)
    second = np.zeros(cap, np.int32)
    count = np.zeros(cap, np.int32)
    t_node = np.empty(cap + 1, np.int32)
    t_start = np.empty(cap + 1, np.int32)
    t_end = np.empty(cap + 1, np.int32)
    t_depth = np.empty(cap + 1, np.int32)
    bin_cnt = np.zeros((3, n_bins), np.int64)
    bin_box = np.empty((3, n_bins, 6))
    right_area = np.empty(n_bins)
    n_nodes = 1
    sp = 0
    t_node[0] = 0
    t_start[0] = 0
    t_end[0] = n
    t_depth[0] = 1
    sp = 1
    if n == 0:
        b_lo[0, :] = INF
        b_hi[0, :] = -INF
        count[0] = 0
        return b_lo, b_hi, first, second, count, order, 0
    while sp > 0:
        sp -= 1
        node = t_node[sp]
        s = t_start[sp]
        e = t_end[sp]
        depth = t_depth[sp]
        # node bounds and centroid bounds
        x0 = y0 = z0 = INF
        x1 = y1 = z1 = -INF
        cx0 = cy0 = cz0 = INF
        cx1 = cy1 = cz1 = -INF
        for i in range(s, e):
            p = i
            x0 = min(x0, lo[p, 0])
            y0 = min(y0, lo[p, 1])
            z0 = min(z0, lo[p, 2])
            x1 = max(x1, hi[p, 0])
            y1 = max(y1, hi[p, 1])
            z1 = max(z1, hi[p, 2])
            cx0 = min(cx0, cen[p, 0])
            cy0 = min(cy0, cen[p, 1])
            cz0 = min(cz0, cen[p, 2])
            cx1 = max(cx1, cen[p, 0])
            cy1 = max(cy1, cen[p, 1])
            cz1 = max(cz1, cen[p, 2])
        b_lo[node, 0] = x0
        b_lo[node, 1] = y0
        b_lo[node, 2] = z0
        b_hi[node, 0] = x1
        b_hi[node, 1] = y1
        b_hi[node, 2] = z1
        cnt = e - s
        first[node] = s
        count[node] = cnt
        if cnt <= 1:
            continue
        c_min = (cx0, cy0, cz0)
        c_ext = (cx1 - cx0, cy1 - cy0, cz1 - cz0)
        # halving from here ends ceil(log2 cnt) levels down: once that reaches the limit,
        # halve (it stays reached along every halving, so no leaf goes deeper)
        if depth + _ceil_log2(cnt) >= max_depth:
            if cnt <= max_leaf:
                continue
            mid = _median_split(lo, hi, cen, order, s, e, c_ext)
            n_nodes = _split_into_tasks(node, s, mid, e, depth, n_nodes, first, second,
                                        count, t_node, t_start, t_end, t_depth, sp)
            sp += 2
            continue
        # binning
        area = _half_area(x0, y0, z0, x1, y1, z1)
        best_cost = INF
        best_axis = -1
        best_bin = -1
        for a in range(3):
            if not (c_ext[a] > 0.0):
                continue
            bin_cnt[a, :] = 0
            bin_box[a, :, 0:3] = INF
            bin_box[a, :, 3:6] = -INF
            scale = n_bins * (1.0 - 1e-9) / c_ext[a]
            for i in range(s, e):
                p = i
                b = int((cen[p, a] - c_min[a]) * scale)
                if b >= n_bins:
                    b = n_bins - 1
                bin_cnt[a, b] += 1
                for k in range(3):
                    bin_box[a, b, k] = min(bin_box[a, b, k], lo[p, k])
                    bin_box[a, b, 3 + k] = max(bin_box[a, b, 3 + k], hi[p, k])
            # sweep from the right: area of bins b..end
            rx0 = ry0 = rz0 = INF
            rx1 = ry1 = rz1 = -INF
            for b in range(n_bins - 1, 0, -1):
                rx0 = min(rx0, bin_box[a, b, 0])
                ry0 = min(ry0, bin_box[a, b, 1])
                rz0 = min(rz0, bin_box[a, b, 2])
                rx1 = max(rx1, bin_box[a, b, 3])
                ry1 = max(ry1, bin_box[a, b, 4])
                rz1 = max(rz1, bin_box[a, b, 5])
                right_area[b] = _half_area(rx0, ry0, rz0, rx1, ry1, rz1)
            # sweep from the left, split between bin b-1 and b
            lx0 = ly0 = lz0 = INF
            lx1 = ly1 = lz1 = -INF
            n_left = 0
            for b in range(1, n_bins):
                lx0 = min(lx0, bin_box[a, b - 1, 0])
                ly0 = min(ly0, bin_box[a, b - 1, 1])
                lz0 = min(lz0, bin_box[a, b - 1, 2])
                lx1 = max(lx1, bin_box[a, b - 1, 3])
                ly1 = max(ly1, bin_box[a, b - 1, 4])
                lz1 = max(lz1, bin_box[a, b - 1, 5])
                n_left += bin_cnt[a, b - 1]
                n_right = cnt - n_left
                if n_left == 0 or n_right == 0:
                    continue
                cost = (_half_area(lx0, ly0, lz0, lx1, ly1, lz1) * ((n_left + block - 1) // block)
                        + right_area[b] * ((n_right + block - 1) // block))
                if cost < best_cost:
                    best_cost = cost
                    best_axis = a
                    best_bin = b
        if best_axis < 0:
            # all centroids coincide: no plane separates them
            if cnt <= max_leaf:
                continue
            mid = (s + e) // 2
        else:
            split_cost = c_trav * area + c_isect * best_cost
            leaf_cost = c_isect * ((cnt + block - 1) // block) * area
            if cnt <= max_leaf and leaf_cost <= split_cost:
                continue
            # partition order[s:e] by bin
            a = best_axis
            scale = n_bins * (1.0 - 1e-9) / c_ext[a]
            i = s
            j = e - 1
            while i <= j:
                b = int((cen[i, a] - c_min[a]) * scale)
                if b >= n_bins:
                    b = n_bins - 1
                if b < best_bin:
                    i += 1
                else:
                    tmp = order[i]
                    order[i] = order[j]
                    order[j] = tmp
                    for k in range(3):
                        x = lo[i, k]
                        lo[i, k] = lo[j, k]
                        lo[j, k] = x
                        x = hi[i, k]
                        hi[i, k] = hi[j, k]
                        hi[j, k] = x
                        x = cen[i, k]
                        cen[i, k] = cen[j, k]
                        cen[j, k] = x
                    j -= 1
            mid = i
        n_nodes = _split_into_tasks(node, s, mid, e, depth, n_nodes, first, second, count,
                                    t_node, t_start, t_end, t_depth, sp)
        sp += 2
    return b_lo, b_hi, first, second, count, order, n_nodes


@inline_scalar
def _split_into_tasks(node, s, mid, e, depth, n_nodes, first, second, count,
                      t_node, t_start, t_end, t_depth, sp):
    """Make `node` inner over [s, mid) and [mid, e) and push both as tasks at sp, sp + 1
    (the left on top); returns the new node count."""
    left = n_nodes
    right = n_nodes + 1
    count[node] = 0
    first[node] = left
    second[node] = right
    t_node[sp] = right
    t_start[sp] = mid
    t_end[sp] = e
    t_depth[sp] = depth + 1
    t_node[sp + 1] = left
    t_start[sp + 1] = s
    t_end[sp + 1] = mid
    t_depth[sp + 1] = depth + 1
    return n_nodes + 2


@scalar
def _ceil_log2(n):
    k = 0
    while (1 << k) < n:
        k += 1
    return k


@inline_scalar
def _swap_prims(lo, hi, cen, order, i, j):
    for k in range(3):
        lo[i, k], lo[j, k] = lo[j, k], lo[i, k]
        hi[i, k], hi[j, k] = hi[j, k], hi[i, k]
        cen[i, k], cen[j, k] = cen[j, k], cen[i, k]
    order[i], order[j] = order[j], order[i]


@inline_scalar
def _median_split(lo, hi, cen, order, s, e, c_ext):
    """Move primitives s..e-1 (their boxes and `order` with them) so that those before
    the middle index have centroids no greater, along the axis of largest centroid
    extent, than those from it on, and return the middle index. Quickselect with Hoare's
    partition about a median of three: no full sort is needed, and loops keep the
    kernel's machine code small (numba's argsort and fancy indexing doubled it, 10 ms
    more to load in every render)."""
    a = 0
    for k in range(1, 3):
        if c_ext[k] > c_ext[a]:
            a = k
    mid = (s + e) // 2
    if c_ext[a] > 0.0:
        left, right = s, e - 1
        while left < right:
            # the median of the values at a quarter, half and three quarters: the middle
            # one alone is the peak of an "organ pipe" (a ring of faces listed from one
            # side), which would cut off a few at a time
            q = (right - left) // 4
            x0, x, x1 = cen[left + q, a], cen[(left + right) // 2, a], cen[right - q, a]
            if x0 > x1:
                x0, x1 = x1, x0
            x = min(max(x, x0), x1)
            i, j = left, right
            while i <= j:
                while cen[i, a] < x:
                    i += 1
                while cen[j, a] > x:
                    j -= 1
                if i <= j:
                    _swap_prims(lo, hi, cen, order, i, j)
                    i += 1
                    j -= 1
            # left..j are <= x, i..right are >= x, j+1..i-1 equal x
            if mid <= j:
                right = j
            elif mid >= i:
                left = i
            else:
                break
    return mid


# ---------------------------------------------------------------- build: collapse to wide

@allocating_scalar
def _collapse(b_lo, b_hi, first, second, count, n_nodes, width):
    """Collapse the binary tree into `width`-wide nodes (largest-area child opened first)."""
    cap = max((n_nodes + 1) // 2, 1)
    bounds = np.empty((cap, 6, width))
    bounds[:, 0:3, :] = INF
    bounds[:, 3:6, :] = -INF
    child = np.zeros((cap, width), np.int32)
    depth_of = np.zeros(cap, np.int32)
    st_b = np.empty(cap + 1, np.int32)
    st_w = np.empty(cap + 1, np.int32)
    slots = np.empty(width, np.int32)
    n_wide = 1
    max_depth = 1
    st_b[0] = 0
    st_w[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        b = st_b[sp]
        w = st_w[sp]
        # gather up to `width` binary nodes below b
        if count[b] > 0 or n_nodes == 1:
            k = 1
            slots[0] = b
        else:
            k = 2
            slots[0] = first[b]
            slots[1] = second[b]
            while k < width:
                best = -1
                best_area = -1.0
                for i in range(k):
                    c = slots[i]
                    if count[c] == 0:
                        ar = _half_area(b_lo[c, 0], b_lo[c, 1], b_lo[c, 2],
                                        b_hi[c, 0], b_hi[c, 1], b_hi[c, 2])
                        if ar > best_area:
                            best_area = ar
                            best = i
                if best < 0:
                    break
                c = slots[best]
                slots[best] = first[c]
                slots[k] = second[c]
                k += 1
        for j in range(k - 1, -1, -1):
            c = slots[j]
            for a in range(3):
                bounds[w, a, j] = b_lo[c, a]
                bounds[w, 3 + a, j] = b_hi[c, a]
            if count[c] > 0:
                child[w, j] = ~((first[c] << LEAF_BITS) | (count[c] - 1))
            elif n_nodes == 1:
                child[w, j] = 0  # empty tree: the root's only slot is empty
            else:
                child[w, j] = n_wide
                depth_of[n_wide] = depth_of[w] + 1
                max_depth = max(max_depth, depth_of[n_wide] + 1)
                st_b[sp] = c
                st_w[sp] = n_wide
                sp += 1
                n_wide += 1
    return bounds[:n_wide].copy(), child[:n_wide].copy(), max_depth


@allocating_scalar
def _round_outward(bounds):
    """float32 copy of the boxes, lo rounded down and hi up, so they only grow."""
    m, six, w = bounds.shape
    out = np.empty((m, six, w), np.float32)
    for i in range(m):
        for k in range(6):
            for j in range(w):
                x = bounds[i, k, j]
                y = np.float32(x)
                if k < 3 and y > x:
                    y = np.nextafter(y, np.float32(-np.inf))
                elif k >= 3 and y < x:
                    y = np.nextafter(y, np.float32(np.inf))
                out[i, k, j] = y
    return out


def _fits_stack(depth, width):
    """A walk pushes at most width - 1 entries per level; the last entry is a scratch slot.
    (A node at level l, the root 1, finds at most 3 (l - 1) entries on the stack, and
    `_sort_push4` writes 4 from there: up to index 3 depth, below the scratch slot, and
    within a lane's own stack.)"""
    return (width - 1) * depth + 2 <= STACK_SIZE


def max_binary_depth(width):
    """Levels of a binary tree whose `width`-wide collapse always fits the traversal
    stack: collapsing never adds levels."""
    return (STACK_SIZE - 2) // (width - 1)


def build_bvh(lo, hi, *, width=WIDTH, max_leaf=MAX_LEAF, n_bins=N_BINS,
              c_trav=C_TRAV, c_isect=C_ISECT, block=1):
    """Binned-SAH BVH over the boxes [lo[i], hi[i]] (arrays (n, 3) float64).

    Node boxes are stored as float32 (half the memory traffic of float64, and four
    children load as one SIMD vector), rounded outward so every stored box contains
    the exact one."""
    lo = np.ascontiguousarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.ascontiguousarray(hi, dtype=np.float64).reshape(-1, 3)
    if lo.shape != hi.shape:
        raise ValueError("lo and hi must have the same shape (n, 3)")
    if not 1 <= max_leaf <= 1 << LEAF_BITS:
        raise ValueError(f"max_leaf must be in 1..{1 << LEAF_BITS}")
    if lo.shape[0] >= 1 << (31 - LEAF_BITS):
        raise ValueError("too many primitives for the leaf encoding")
    # The SAH tree; if it is too deep for the traversal stack (a chain of nested boxes,
    # each split off the rest), build again with the binary depth limited.
    for max_depth in (1 << 30, max_binary_depth(width)):
        b_lo, b_hi, first, second, count, order, n_nodes = _build_binary(
            lo, hi, max_leaf, n_bins, c_trav, c_isect, block, max_depth)
        bounds, child, depth = _collapse(b_lo, b_hi, first, second, count, max(n_nodes, 1), width)
        if _fits_stack(depth, width):
            break
    else:  # only for width > 4 and more primitives than halving can fit in that depth
        raise ValueError(f"BVH too deep ({depth} levels) for the traversal stack")
    bounds = _round_outward(bounds)
    return BVH(bounds=bounds, child=_fill_empty_slots(bounds, child), prim_order=order,
               depth=int(depth))


def _empty_slots(bounds):
    """(m, width) bool: the child slots that hold no box (lo = +inf > hi = -inf)."""
    return ~(bounds[:, 0, :] <= bounds[:, 3, :])


def _fill_empty_slots(bounds, child):
    """Point every empty child slot (box lo = +inf, hi = -inf) at a leaf of the tree
    instead of at node 0. No ray with a finite origin and direction enters such a box,
    but one whose three slabs are all NaN (no finite origin coordinate, say) enters
    every box, since a NaN slab is ignored: through node 0 it would walk back to the
    root for ever, past the end of its stack. Through a leaf it tests a few primitives,
    hits none, and its walk ends. A tree without leaves (no primitives) keeps node 0."""
    empty = _empty_slots(bounds)
    leaves = child[(child < 0) & ~empty]
    if leaves.size == 0:
        return child
    return np.where(empty, leaves[0], child).astype(np.int32)


@allocating_scalar
def _triangle_boxes(vertices, triangles):
    f = triangles.shape[0]
    lo = np.empty((f, 3))
    hi = np.empty((f, 3))
    ok = np.empty(f, np.bool_)
    for i in range(f):
        ia = triangles[i, 0]
        ib = triangles[i, 1]
        ic = triangles[i, 2]
        for k in range(3):
            a = vertices[ia, k]
            b = vertices[ib, k]
            c = vertices[ic, k]
            lo[i, k] = min(a, b, c)
            hi[i, k] = max(a, b, c)
        ok[i] = not triangle_is_degenerate(
            vertices[ia, 0], vertices[ia, 1], vertices[ia, 2],
            vertices[ib, 0], vertices[ib, 1], vertices[ib, 2],
            vertices[ic, 0], vertices[ic, 1], vertices[ic, 2])
    return lo, hi, ok


@allocating_scalar
def _packetize(child, empty, faces, vertices, triangles, lanes):
    """Triangles in leaf order as SoA packets of `lanes` (docs/bvh.md, "Leaves").

    Every leaf starts a new packet; a leaf of n triangles takes ceil(n / lanes) packets,
    the unused lanes of its last packet repeat its last triangle (same result, so the
    packet test needs no lane mask) and have index -1. Returns the packets
    (P, 9, lanes) float64 (row 3 v + k: coordinate k of vertex v), the face index per
    slot (P * lanes,) int32 and `child` with leaf starts rewritten to slots. Empty
    slots (`empty`, pointing at some leaf: `_fill_empty_slots`) are left for the caller
    to point at a leaf again."""
    m, width = child.shape
    n_packets = 0
    for w in range(m):
        for j in range(width):
            c = child[w, j]
            if c < 0 and not empty[w, j]:
                cnt = ((~c) & ((1 << LEAF_BITS) - 1)) + 1
                n_packets += (cnt + lanes - 1) // lanes
    packets = np.empty((n_packets, 9, lanes))
    index = np.full(n_packets * lanes, -1, np.int32)
    out = child.copy()
    p = 0
    for w in range(m):
        for j in range(width):
            c = child[w, j]
            if c >= 0 or empty[w, j]:
                continue
            r = ~c
            s = r >> LEAF_BITS
            cnt = (r & ((1 << LEAF_BITS) - 1)) + 1
            n_p = (cnt + lanes - 1) // lanes
            for q in range(n_p * lanes):
                face = faces[s + min(q, cnt - 1)]
                slot = p * lanes + q
                if q < cnt:
                    index[slot] = face
                for v in range(3):
                    idx = triangles[face, v]
                    for k in range(3):
                        packets[slot // lanes, 3 * v + k, slot % lanes] = vertices[idx, k]
            out[w, j] = ~(((p * lanes) << LEAF_BITS) | (cnt - 1))
            p += n_p
    return packets, index, out


def build_mesh_bvh(vertices, triangles, **build_options):
    """BVH over a triangle mesh: vertices (V, 3) float64, triangles (F, 3) int32.

    The SAH prices a leaf by its packets of 4 triangles (`block`=4), and the leaves'
    triangles are stored as those packets (`_packetize`)."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
    triangles = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
        raise ValueError("triangle index out of range")
    lo, hi, ok = _triangle_boxes(vertices, triangles)
    keep = np.flatnonzero(ok).astype(np.int32)
    build_options.setdefault("block", LANES)
    bvh = build_bvh(lo[keep], hi[keep], **build_options)
    faces = keep[bvh.prim_order]
    packets, index, child = _packetize(bvh.child, _empty_slots(bvh.bounds), faces, vertices, triangles, LANES)
    bvh = BVH(bounds=bvh.bounds, child=_fill_empty_slots(bvh.bounds, child),
              prim_order=bvh.prim_order, depth=bvh.depth)
    return MeshBVH(bvh=bvh, tri_verts=packets, tri_index=index, n_faces=len(triangles))


def pack_meshes(meshes):
    """Concatenate MeshBVHs into one PackedMeshes (node and leaf references made global)."""
    widths = {m.bvh.bounds.shape[2] for m in meshes}
    if len(widths) > 1:
        raise ValueError("all meshes must have the same node width")
    width = widths.pop() if widths else WIDTH
    node_offset = np.zeros(len(meshes) + 1, np.int64)
    tri_offset = np.zeros(len(meshes) + 1, np.int64)
    for i, m in enumerate(meshes):
        node_offset[i + 1] = node_offset[i] + len(m.bvh.child)
        tri_offset[i + 1] = tri_offset[i] + len(m.tri_index)
    if tri_offset[-1] >= 1 << (31 - LEAF_BITS) or node_offset[-1] >= 1 << 31:
        raise ValueError("too many triangles for the leaf encoding")
    childs = []
    for i, m in enumerate(meshes):
        c = m.bvh.child.astype(np.int64)
        leaf = c < 0
        inner = np.where(leaf, 0, c + node_offset[i])
        leaf_ref = ~(~c + (tri_offset[i] << LEAF_BITS))
        childs.append(np.where(leaf, leaf_ref, inner).astype(np.int32))
    if meshes:
        bounds = np.concatenate([m.bvh.bounds for m in meshes])
        child = np.concatenate(childs)
        verts = np.concatenate([m.tri_verts for m in meshes])
        index = np.concatenate([m.tri_index for m in meshes])
    else:
        bounds = np.empty((0, 6, width), np.float32)
        child = np.empty((0, width), np.int32)
        verts = np.empty((0, 9, LANES))
        index = np.empty(0, np.int32)
    return PackedMeshes(
        node_bounds=np.ascontiguousarray(bounds), node_child=np.ascontiguousarray(child),
        tri_verts=np.ascontiguousarray(verts), tri_index=np.ascontiguousarray(index),
        node_offset=node_offset.astype(np.int32), tri_offset=tri_offset.astype(np.int32))


# ---------------------------------------------------------------- traversal

_new_stack_i32 = stack_array(numba.types.int32, STACK_SIZE)
_new_stack_f64 = stack_array(numba.types.float64, STACK_SIZE)
_new_lane_list = stack_array(numba.types.int32, LANE_CHUNK)
_new_key_stack = stack_array(numba.types.int64, STACK_SIZE)
_new_lane_key_stacks = stack_array(numba.types.int64, LANE_STACKS)


@scalar
def _safe_inverse(d):
    """1/d keeping the sign of zero: 1/+0 = +inf, 1/-0 = -inf (error_model='numpy')."""
    return np.float64(1.0) / d  # (np.float64: also inf, not an exception, without the JIT)


@inline_scalar
def _slab_setup(dx, dy, dz):
    """A ray's constants for `_slab` and `_box4`: its inverse direction (`_safe_inverse`),
    and per axis the row of the near plane (lo where 1/d >= 0: 0, 1, 2; else hi: 3, 4, 5)
    and of the far one: (ix, iy, iz, nx, ny, nz, fx, fy, fz)."""
    ix = _safe_inverse(dx)
    iy = _safe_inverse(dy)
    iz = _safe_inverse(dz)
    nx = 0 if ix >= 0.0 else 3
    ny = 1 if iy >= 0.0 else 4
    nz = 2 if iz >= 0.0 else 5
    return ix, iy, iz, nx, ny, nz, 3 - nx, 5 - ny, 7 - nz


@inline_scalar
def _slab(bounds, node, j, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max):
    """Entry distance of the ray into child box j of `node`, or inf if it misses.

    nx is 0 (lo_x is the near plane) when ix >= 0 else 3; fx is the far plane (3 or 0).
    A 0 * inf = NaN slab (origin on the plane, d = 0) is ignored by the ordered
    comparisons `a if a > b else b`, which is right: that ray lies in the slab.
    """
    # np.float64: without the JIT, numpy 2 would keep float32 box - float in float32
    tn = 0.0
    tf = INF
    t = (np.float64(bounds[node, nx, j]) - ox) * ix
    tn = t if t > tn else tn
    t = (np.float64(bounds[node, ny, j]) - oy) * iy
    tn = t if t > tn else tn
    t = (np.float64(bounds[node, nz, j]) - oz) * iz
    tn = t if t > tn else tn
    t = (np.float64(bounds[node, fx, j]) - ox) * ix
    tf = t if t < tf else tf
    t = (np.float64(bounds[node, fy, j]) - oy) * iy
    tf = t if t < tf else tf
    t = (np.float64(bounds[node, fz, j]) - oz) * iz
    tf = t if t < tf else tf
    tf = tf * T_FAR_WIDEN
    t_cut = t_far_max * TIE_WIDEN  # (ties: a box entered a few ulps beyond the closest hit)
    tf = tf if tf < t_cut else t_cut
    return tn if tn <= tf else INF


def _box4_python(bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max):
    """Entry distances into the 4 child boxes of `node` (inf for a miss)."""
    return (_slab(bounds, node, 0, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max),
            _slab(bounds, node, 1, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max),
            _slab(bounds, node, 2, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max),
            _slab(bounds, node, 3, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_far_max))


def _box4_cone_python(bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, lx, ly, lz, hx, hy, hz,
                      t_far_max):
    """Entry distances into the 4 child boxes of `node` (inf for a miss) of a cone of
    rays from one origin whose inverse directions lie in [lx, hx] x [ly, hy] x [lz, hz],
    all in one octant: the nearest entry of any of them, or inf if none can enter.
    Over the cone, a plane at signed distance d from the origin is reached between
    d·l and d·h: the near planes at the smaller, the far planes at the larger."""
    out = []
    for j in range(4):
        tn = 0.0
        tf = INF
        for o, near, far, lo, hi in ((ox, nx, fx, lx, hx), (oy, ny, fy, ly, hy), (oz, nz, fz, lz, hz)):
            d = np.float64(bounds[node, near, j]) - o
            t = d * (lo if d >= 0.0 else hi)
            tn = t if t > tn else tn
            d = np.float64(bounds[node, far, j]) - o
            t = d * (hi if d >= 0.0 else lo)
            tf = t if t < tf else tf
        tf = tf * T_FAR_WIDEN
        t_cut = t_far_max * TIE_WIDEN
        tf = tf if tf < t_cut else t_cut
        out.append(tn if tn <= tf else INF)
    return out[0], out[1], out[2], out[3]


def _splat4(builder, x):
    """The LLVM of a <4 x double> whose four lanes are the double x."""
    v = ir.Constant(ir.VectorType(ir.DoubleType(), 4), ir.Undefined)
    for lane in range(4):
        v = builder.insert_element(v, x, ir.Constant(ir.IntType(32), lane))
    return v


def _box4_codegen(cone, shared_origin=False):
    """The LLVM of `_box4` (cone False; arguments bounds, node, nx .. fz, ox, oy, oz,
    ix, iy, iz, t_max) or of `_box4_cone` (cone True; the inverse direction bounds
    lx, ly, lz, hx, hy, hz in place of ix, iy, iz). Each of the six planes is a
    <4 x float> load widened to <4 x double>; the comparisons are `_slab`'s ordered
    selects, so a NaN slab is ignored. With `shared_origin`, `_box4_shared_origin`
    (arguments planes, nx .. fz, ix, iy, iz, t_max): each plane minus the origin is a
    <4 x double> load of the caller's planes, the rest the same."""
    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, value=args[0])
        i64 = ir.IntType(64)
        v4f = ir.VectorType(ir.FloatType(), 4)
        v4d = ir.VectorType(ir.DoubleType(), 4)
        argtys = signature.args

        def as_i64(k):
            return context.cast(builder, args[k], argtys[k], numba.types.int64)

        def as_f64(k):
            return context.cast(builder, args[k], argtys[k], numba.types.float64)

        def splat(x):
            return _splat4(builder, x)

        if shared_origin:
            rows, inv = 1, 7  # argument indices of nx and ix

            def minus_origin(k, a):
                off = builder.mul(as_i64(k), ir.Constant(i64, 4))
                ptr = builder.gep(ary.data, [off])
                return builder.load(builder.bitcast(ptr, v4d.as_pointer()), align=8)
        else:
            rows, inv = 2, 11
            base = builder.mul(as_i64(1), ir.Constant(i64, 24))

            def minus_origin(k, a):
                off = builder.add(base, builder.mul(as_i64(k), ir.Constant(i64, 4)))
                ptr = builder.gep(ary.data, [off])
                vec = builder.load(builder.bitcast(ptr, v4f.as_pointer()), align=4)
                return builder.fsub(builder.fpext(vec, v4d), splat(as_f64(8 + a)))

        zero = splat(ir.Constant(ir.DoubleType(), 0.0))
        tn = zero
        tf = splat(ir.Constant(ir.DoubleType(), float("inf")))
        for a in range(3):
            dn = minus_origin(rows + a, a)
            df = minus_origin(rows + 3 + a, a)
            if cone:  # the cone's first entry and last exit (`_box4_cone_python`)
                lo = splat(as_f64(inv + a))
                hi = splat(as_f64(inv + 3 + a))
                inv_n = builder.select(builder.fcmp_ordered(">=", dn, zero), lo, hi)
                inv_f = builder.select(builder.fcmp_ordered(">=", df, zero), hi, lo)
            else:
                inv_n = inv_f = splat(as_f64(inv + a))
            t = builder.fmul(dn, inv_n)
            tn = builder.select(builder.fcmp_ordered(">", t, tn), t, tn)
            t = builder.fmul(df, inv_f)
            tf = builder.select(builder.fcmp_ordered("<", t, tf), t, tf)
        tf = builder.fmul(tf, splat(ir.Constant(ir.DoubleType(), T_FAR_WIDEN)))
        tm = splat(builder.fmul(as_f64(len(args) - 1), ir.Constant(ir.DoubleType(), TIE_WIDEN)))
        tf = builder.select(builder.fcmp_ordered("<", tf, tm), tf, tm)
        res = builder.select(builder.fcmp_ordered("<=", tn, tf), tn,
                             splat(ir.Constant(ir.DoubleType(), float("inf"))))
        lanes = [builder.extract_element(res, ir.Constant(ir.IntType(32), lane))
                 for lane in range(4)]
        return context.make_tuple(builder, signature.return_type, lanes)
    return codegen


def _box4_shared_origin_python(planes, nx, ny, nz, fx, fy, fz, ix, iy, iz, t_far_max):
    """`_box4_python` for a ray whose origin o the caller has already subtracted:
    planes[4 k + j] = plane k of child j minus o's coordinate on that axis
    (`_planes_minus_origin`). It is the cone of one ray (l = h = its inverse direction)
    from the origin 0, where d - 0 = d: the same operations on the same values as
    `_box4`, so the same entry distances, bit for bit."""
    return _box4_cone_python(planes.reshape(1, 6, 4), 0, nx, ny, nz, fx, fy, fz, 0.0, 0.0, 0.0,
                             ix, iy, iz, ix, iy, iz, t_far_max)


def _float32_boxes(bounds):
    """Does the intrinsic get what it reads: float32 C-contiguous (m, 6, 4) bounds?"""
    return (isinstance(bounds, numba.types.Array) and bounds.dtype == numba.types.float32
            and bounds.ndim == 3 and bounds.layout == "C")


if numba.config.DISABLE_JIT:
    _box4 = _box4_python
    _box4_cone = _box4_cone_python
else:
    @intrinsic
    def _box4(typingctx, bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, tmax):
        """`_box4_python` as one SIMD sequence (`_box4_codegen`)."""
        if not _float32_boxes(bounds):
            return None
        sig = numba.types.UniTuple(numba.types.float64, 4)(
            bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, tmax)
        return sig, _box4_codegen(cone=False)

    @intrinsic
    def _box4_cone(typingctx, bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, lx, ly, lz,
                   hx, hy, hz, tmax):
        """`_box4_cone_python` as one SIMD sequence (`_box4_codegen`)."""
        if not _float32_boxes(bounds):
            return None
        sig = numba.types.UniTuple(numba.types.float64, 4)(
            bounds, node, nx, ny, nz, fx, fy, fz, ox, oy, oz, lx, ly, lz, hx, hy, hz, tmax)
        return sig, _box4_codegen(cone=True)


if numba.config.DISABLE_JIT:
    _box4_shared_origin = _box4_shared_origin_python
else:
    @intrinsic
    def _box4_shared_origin(typingctx, planes, nx, ny, nz, fx, fy, fz, ix, iy, iz, tmax):
        """`_box4_shared_origin_python` as one SIMD sequence."""
        if not (isinstance(planes, numba.types.Array) and planes.dtype == numba.types.float64
                and planes.ndim == 1 and planes.layout == "C"):
            return None
        sig = numba.types.UniTuple(numba.types.float64, 4)(
            planes, nx, ny, nz, fx, fy, fz, ix, iy, iz, tmax)
        return sig, _box4_codegen(cone=False, shared_origin=True)


MISS_KEY = 2.0 ** 1023  # `_order4`'s key of a missed box (finite, so its low bits stay a number)


def _sort4_ir(builder, keys):
    """The LLVM of sorting a <4 x i64> of signed keys ascending: the 5-comparator network
    (0,1)(2,3)(0,2)(1,3)(1,2) as three stages of shuffles, compares and selects, with no
    branch that depends on the data (`_order4`, `_sort_push4`)."""
    v4i32 = ir.VectorType(ir.IntType(32), 4)

    def stage(k, partner, pick):
        other = builder.shuffle_vector(k, k, ir.Constant(v4i32, partner))
        less = builder.icmp_signed("<", k, other)
        lo = builder.select(less, k, other)
        hi = builder.select(less, other, k)
        return builder.shuffle_vector(lo, hi, ir.Constant(v4i32, pick))

    keys = stage(keys, [1, 0, 3, 2], [0, 5, 2, 7])
    keys = stage(keys, [2, 3, 0, 1], [0, 1, 6, 7])
    return stage(keys, [0, 2, 1, 3], [0, 1, 6, 3])


def _order4_python(t0, t1, t2, t3):
    """Sort the four entry distances of `_box4` (inf = missed): returns the distances in
    increasing order, each rounded down by at most 3 ulp, the child index j of each, and
    h, the number of boxes hit. The sort is on keys: the bits of t (t >= 0, so they sort
    as integers do) with the two lowest replaced by j, which makes the keys distinct;
    misses get MISS_KEY and sort last. A returned distance is its key with those two bits
    cleared, so it is never above t: a pop that drops entries at or beyond the closest
    hit can then never drop a child that holds a closer one."""
    ts = np.minimum(np.array([t0, t1, t2, t3], np.float64), MISS_KEY)
    keys = np.sort((ts.view(np.int64) & ~np.int64(3)) | np.arange(4, dtype=np.int64))
    dist = (keys & ~np.int64(3)).view(np.float64)
    js = keys & 3
    h = int(t0 < MISS_KEY) + int(t1 < MISS_KEY) + int(t2 < MISS_KEY) + int(t3 < MISS_KEY)
    return (dist[0], dist[1], dist[2], dist[3], int(js[0]), int(js[1]), int(js[2]), int(js[3]), h)


if numba.config.DISABLE_JIT:
    _order4 = _order4_python
else:
    @intrinsic
    def _order4(typingctx, t0, t1, t2, t3):
        """`_order4_python` in vector registers: the keys are made and compared as
        <4 x i64> (so denormal t, as near 0, sort right whatever the FP mode), sorted by
        the 5-comparator network (0,1)(2,3)(0,2)(1,3)(1,2) as shuffles and selects, with
        no branch that depends on the data."""
        f64, i64t = numba.types.float64, numba.types.int64
        sig = numba.types.Tuple((f64,) * 4 + (i64t,) * 5)(t0, t1, t2, t3)

        def codegen(context, builder, signature, args):
            i32, i64 = ir.IntType(32), ir.IntType(64)
            v4d, v4i = ir.VectorType(ir.DoubleType(), 4), ir.VectorType(i64, 4)
            t = ir.Constant(v4d, ir.Undefined)
            for lane in range(4):
                x = context.cast(builder, args[lane], signature.args[lane], f64)
                t = builder.insert_element(t, x, ir.Constant(i32, lane))
            big = ir.Constant(v4d, [MISS_KEY] * 4)
            hit = builder.fcmp_ordered("<", t, big)
            t = builder.select(hit, t, big)
            low = ir.Constant(v4i, [3] * 4)
            keys = builder.or_(builder.and_(builder.bitcast(t, v4i), builder.not_(low)),
                               ir.Constant(v4i, [0, 1, 2, 3]))
            keys = _sort4_ir(builder, keys)
            dist = builder.bitcast(builder.and_(keys, builder.not_(low)), v4d)
            js = builder.and_(keys, low)
            h = builder.call(builder.module.declare_intrinsic("llvm.ctpop", [ir.IntType(4)]),
                             [builder.bitcast(hit, ir.IntType(4))])
            out = [builder.extract_element(dist, ir.Constant(i32, k)) for k in range(4)]
            out += [builder.extract_element(js, ir.Constant(i32, k)) for k in range(4)]
            out.append(builder.zext(h, i64))
            return context.make_tuple(builder, signature.return_type, out)
        return sig, codegen


@inline_scalar
def _push_slots(sp, scratch, h):
    """Where `_push_sorted` writes the hits 2, 3, 4 of `_order4` (h of them hit): far to
    near from stack size sp, a miss to the scratch slot. Written as arithmetic, not as
    conditional expressions, which numba makes into branches that the CPU mispredicts
    at every other node (docs/bvh.md, "Interleaved traversal"). The positions are
    unsigned (never negative here), which spares each access numba's negative-index
    check (docs/bvh.md, "Ray streams")."""
    d = sp + h - 2 - scratch  # the nearest pushed hit's slot, from the scratch slot
    p1 = np.uint64(scratch + (h > 1) * d)
    p2 = np.uint64(scratch + (h > 2) * (d - 1))
    p3 = np.uint64(scratch + (h > 3) * (d - 2))
    return p1, p2, p3


@inline_scalar
def _push_sorted(node_child, ref, st_t, st_ref, sp, scratch, h, k1, k2, k3, j0, j1, j2, j3):
    """After `_order4` with h >= 1 boxes hit: push hits 2..h far to near (a miss goes to
    the scratch slot instead, so there is no branch per child) and return the nearest
    child, visited next without a trip through the stack, with the new stack size."""
    p1, p2, p3 = _push_slots(sp, scratch, h)
    node = np.uint64(ref)
    st_t[p3] = k3
    st_ref[p3] = node_child[node, np.uint64(j3)]
    st_t[p2] = k2
    st_ref[p2] = node_child[node, np.uint64(j2)]
    st_t[p1] = k1
    st_ref[p1] = node_child[node, np.uint64(j1)]
    return node_child[node, np.uint64(j0)], sp + h - 1


# ---------------------------------------------------------------- stack keys
# A stack entry of the single-ray walks is one int64 key: the high 32 bits of the
# entry distance's float64 (the distance rounded down to 20 bits of mantissa), the
# child ref in the low 32 (docs/bvh.md, "Stack keys"). Non-negative float64 bits sort
# as their values do, so keys sort by distance; the entries of one node's four
# children are sorted and pushed by one vector store (`_sort_push4`).

KEY_MISS = (1 << 63) - 1  # the key of a missed box: above every hit's ...
KEY_NONE = -(1 << 63)     # ... and below every hit's (`_sort_push4`'s store)


KEY_LOW = 0xFFFFFFFF  # a key's child ref
KEY_HIGH = -(1 << 32)  # a key's distance (as int64: the bits above KEY_LOW)


def _f64_bits_python(t):
    """The bits of float64 t as a signed int64."""
    return int(np.array(t, np.float64).view(np.int64))


def _sort_push4_python(node_child, ref, st_key, sp, t0, t1, t2, t3):
    """Sort the four children of node `ref` by their entry distances t0..t3 (`_box4`;
    inf = missed) and push the hits but the nearest far to near from stack size sp.
    Returns (the nearest hit child, h the number of boxes hit); with h = 0 nothing is
    pushed and the child returned is -1, meaningless. `node_child` has 4 columns.
    Writes the four entries sp .. sp + 3, whole: the far hits at sp .. sp + h - 2, then
    the nearest and the misses (KEY_NONE), at and above the new stack size sp + h - 1,
    where nothing is read (docs/bvh.md, "Stack keys")."""
    ts = (t0, t1, t2, t3)
    keys = [(_f64_bits_python(t) & KEY_HIGH) | (int(node_child[ref, j]) & KEY_LOW)
            for j, t in enumerate(ts)]
    h = sum(t < INF for t in ts)
    st_key[sp:sp + 4] = sorted((k if t < INF else KEY_NONE for k, t in zip(keys, ts)),
                               reverse=True)
    return _key_ref(min(k if t < INF else KEY_MISS for k, t in zip(keys, ts))), h


@inline_scalar
def _key_ref(key):
    """The child ref in a stack key's low 32 bits (signed)."""
    return ((key & KEY_LOW) ^ 0x80000000) - 0x80000000


if numba.config.DISABLE_JIT:
    _f64_bits = _f64_bits_python
    _sort_push4 = _sort_push4_python
else:
    @intrinsic
    def _f64_bits(typingctx, t):
        """`_f64_bits_python`."""
        def codegen(context, builder, signature, args):
            t = context.cast(builder, args[0], signature.args[0], numba.types.float64)
            return builder.bitcast(t, ir.IntType(64))
        return numba.types.int64(t), codegen

    @intrinsic
    def _sort_push4(typingctx, node_child, ref, st_key, sp, t0, t1, t2, t3):
        """`_sort_push4_python` in vector registers: the keys made as <4 x i64>, a miss
        KEY_NONE, sorted by `_order4`'s network, reversed, and stored whole at sp. (A
        masked store of the far hits alone, which touched nothing above them, made the
        lanes 1.2-1.6× slower on AMD's Zen 3: docs/bvh.md, "One whole store, not a
        masked one".) The nearest is a minimum over the hits, apart from the sort, so
        that it does not wait for the sort (alone, that measured within the noise)."""
        if not (isinstance(node_child, numba.types.Array) and node_child.ndim == 2
                and node_child.dtype == numba.types.int32 and node_child.layout == "C"
                and isinstance(st_key, numba.types.Array) and st_key.dtype == numba.types.int64
                and st_key.ndim == 1 and st_key.layout == "C"):
            return None
        sig = numba.types.UniTuple(numba.types.int64, 2)(node_child, ref, st_key, sp,
                                                          t0, t1, t2, t3)

        def codegen(context, builder, signature, args):
            i32, i64 = ir.IntType(32), ir.IntType(64)
            v4d, v4i = ir.VectorType(ir.DoubleType(), 4), ir.VectorType(i64, 4)
            v4i32 = ir.VectorType(i32, 4)
            children = context.make_array(signature.args[0])(context, builder, value=args[0])
            stack = context.make_array(signature.args[2])(context, builder, value=args[2])
            t = ir.Constant(v4d, ir.Undefined)
            for lane in range(4):
                x = context.cast(builder, args[4 + lane], signature.args[4 + lane],
                                 numba.types.float64)
                t = builder.insert_element(t, x, ir.Constant(i32, lane))
            hit = builder.fcmp_ordered("<", t, ir.Constant(v4d, [float("inf")] * 4))
            bits = builder.and_(builder.bitcast(t, v4i), ir.Constant(v4i, [KEY_HIGH] * 4))
            node = context.cast(builder, args[1], signature.args[1], numba.types.int64)
            row = builder.gep(children.data, [builder.mul(node, ir.Constant(i64, 4))])
            refs = builder.load(builder.bitcast(row, v4i32.as_pointer()), align=4)
            keys = builder.or_(bits, builder.zext(refs, v4i))

            def lesser(k, partner):  # lane by lane, the lesser of k and its partner lane
                other = builder.shuffle_vector(k, k, ir.Constant(v4i32, partner))
                return builder.select(builder.icmp_signed("<", k, other), k, other)

            least = builder.select(hit, keys, ir.Constant(v4i, [KEY_MISS] * 4))
            least = lesser(lesser(least, [2, 3, 0, 1]), [1, 0, 3, 2])
            pushed = _sort4_ir(builder, builder.select(hit, keys,
                                                       ir.Constant(v4i, [KEY_NONE] * 4)))
            far_first = builder.shuffle_vector(pushed, pushed, ir.Constant(v4i32, [3, 2, 1, 0]))
            at = context.cast(builder, args[3], signature.args[3], numba.types.int64)
            builder.store(far_first, builder.bitcast(builder.gep(stack.data, [at]),
                                                     v4i.as_pointer()), align=8)
            h = builder.zext(builder.call(
                builder.module.declare_intrinsic("llvm.ctpop", [ir.IntType(4)]),
                [builder.bitcast(hit, ir.IntType(4))]), i64)
            nearest = builder.sext(builder.trunc(builder.extract_element(
                least, ir.Constant(i32, 0)), i32), i64)
            return context.make_tuple(builder, signature.return_type, [nearest, h])
        return sig, codegen


@inline_scalar
def _cut_key(t_limit):
    """Keys below this may still hold a hit closer than t_limit (or tied with it: the
    limit is widened by TIE_WIDEN), rounded up to the keys' 20 bits of mantissa: a
    key's distance is rounded down, so an entry is dropped only where its box is
    entered at or beyond the limit. (A limit >= 0, or NaN: a ray with nothing to find.)"""
    return (_f64_bits(t_limit * TIE_WIDEN) + KEY_LOW) & KEY_HIGH


@inline_scalar
def _entry_key(t, ref):
    """The stack key of child ref entered at distance t."""
    # (np.int64: without the JIT numpy refuses to mask an int32 with KEY_LOW)
    return (_f64_bits(t) & KEY_HIGH) | (np.int64(ref) & KEY_LOW)


@inline_scalar
def _pop_key(st_key, sp, base, cut):
    """Pop the stack of keys (entries base .. sp - 1) down to the nearest key below cut
    (`_cut_key`); the others are dropped without touching their nodes. Returns (found,
    its ref, the new stack size)."""
    while sp > base:
        sp -= 1
        k = st_key[np.uint64(sp)]
        if k < cut:
            return True, _key_ref(k), sp
    return False, -1, sp


@inline_scalar
def _tri_test(tri_verts, i, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_max):
    """Watertight test of triangle slot i (packet i >> 2, lane i & 3): (t, b1, b2, δt).
    Its limit is t_max widened by TIE_WIDEN (the scaled comparison t·det < t_max·det can
    reject a hit whose t rounds to exactly t_max); the caller decides on t against t_max
    itself."""
    return _tri_test_within(tri_verts, i, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                            t_max * TIE_WIDEN)


@inline_scalar
def _tri_test_within(tri_verts, i, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_limit):
    """`_tri_test` with the limit as given (already widened)."""
    # unsigned indices: numba indexes them as they are, without the wraparound of
    # negative ones (docs/bvh.md, "Unsigned list positions")
    p = np.uint64(i >> 2)
    q = np.uint64(i & 3)
    a = (np.uint64(kx), np.uint64(ky), np.uint64(kz))
    b = (a[0] + np.uint64(3), a[1] + np.uint64(3), a[2] + np.uint64(3))
    c = (a[0] + np.uint64(6), a[1] + np.uint64(6), a[2] + np.uint64(6))
    return watertight_core(
        tri_verts[p, a[0], q] - okx, tri_verts[p, a[1], q] - oky, tri_verts[p, a[2], q] - okz,
        tri_verts[p, b[0], q] - okx, tri_verts[p, b[1], q] - oky, tri_verts[p, b[2], q] - okz,
        tri_verts[p, c[0], q] - okx, tri_verts[p, c[1], q] - oky, tri_verts[p, c[2], q] - okz,
        sx, sy, sz, t_limit)


def _tri4_closest_python(tri_verts, tri_index, p, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                         t_limit):
    """The watertight test (`watertight_core`) of the 4 lanes of packet p against one
    ray, limit t_limit (widened as `_tri_test` widens its t_max). Returns (t, b1, b2,
    δt, q) of lane q, the nearest hit and of those the lowest face, never a packet's
    padding lane (face -1); t = inf and q = -1 if no lane is hit."""
    lane_test = getattr(_tri_test_within, "py_func", _tri_test_within)  # (Python, JIT or not)
    best = (INF, 0.0, 0.0, 0.0, -1)
    for q in range(4):
        t, b1, b2, dt = lane_test(tri_verts, 4 * p + q, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                                  t_limit)
        face = tri_index[4 * p + q]
        if t < INF and face >= 0 and (best[4] < 0 or t < best[0] or (
                t == best[0] and face < tri_index[4 * p + best[4]])):
            best = (t, b1, b2, dt, q)
    return best


def _tri4_codegen(context, builder, signature, args):
    """The LLVM of `_tri4_closest`: `watertight_core` on <4 x double> lanes, each
    operation the scalar one in its order, so a lane's values are the scalar test's bit
    for bit (LLVM fuses no multiply-adds unless told to). In three parts, each run only
    when the one before leaves a lane that may hit: the edge functions (a lane whose
    three are non-zero and of mixed signs is missed: the prefilter); their exact
    re-computation where one is exactly 0 (rare); then t, its range and error bound,
    and the choice of the lane."""
    ary = context.make_array(signature.args[0])(context, builder, value=args[0])
    idx = context.make_array(signature.args[1])(context, builder, value=args[1])
    i32, i64, dbl = ir.IntType(32), ir.IntType(64), ir.DoubleType()
    v4d, v4i = ir.VectorType(dbl, 4), ir.VectorType(i32, 4)
    argtys = signature.args

    def arg(k, ty):
        return context.cast(builder, args[k], argtys[k], ty)

    def splat(x):
        return _splat4(builder, x)

    def const(x):
        return ir.Constant(v4d, [x] * 4)

    def fold(op, xs):
        out = xs[0]
        for x in xs[1:]:
            out = op(out, x)
        return out

    def add(*xs):
        return fold(builder.fadd, xs)

    def mul(*xs):
        return fold(builder.fmul, xs)

    def either(*cs):
        return fold(builder.or_, cs)

    def both(*cs):
        return fold(builder.and_, cs)

    def cmp(op, a, b):
        return builder.fcmp_ordered(op, a, b)

    def any_lane(m):
        return builder.icmp_unsigned("!=", builder.bitcast(m, ir.IntType(4)),
                                     ir.Constant(ir.IntType(4), 0))

    p = arg(2, numba.types.int64)
    base = builder.mul(p, ir.Constant(i64, 36))

    def row(k, extra):  # coordinate k (an argument: kx, ky or kz) of vertex `extra` / 3
        r = builder.add(arg(k, numba.types.int64), ir.Constant(i64, extra))
        ptr = builder.gep(ary.data, [builder.add(base, builder.mul(r, ir.Constant(i64, 4)))])
        return builder.load(builder.bitcast(ptr, v4d.as_pointer()), align=8)

    okx, oky, okz, sx, sy, sz, t_limit = (splat(arg(k, numba.types.float64))
                                          for k in range(6, 13))
    xs, ys, zs = [], [], []
    for v in range(3):  # translated (a - o), sheared x, y (a_x - s_x a_z)
        z = builder.fsub(row(5, 3 * v), okz)
        xs.append(builder.fsub(builder.fsub(row(3, 3 * v), okx), builder.fmul(sx, z)))
        ys.append(builder.fsub(builder.fsub(row(4, 3 * v), oky), builder.fmul(sy, z)))
        zs.append(z)
    (axs, bxs, cxs), (ays, bys, cys) = xs, ys
    products = ((cxs, bys, cys, bxs), (axs, cys, ays, cxs), (bxs, ays, bys, axs))
    es = [builder.fsub(builder.fmul(a, b), builder.fmul(c, d)) for a, b, c, d in products]
    zero = const(0.0)

    def missed(e0, e1, e2):  # mixed signs
        return both(either(*(cmp("<", e, zero) for e in (e0, e1, e2))),
                    either(*(cmp(">", e, zero) for e in (e0, e1, e2))))

    exact_zero = [builder.fcmp_ordered("==", e, zero) for e in es]
    nz = builder.not_(either(*exact_zero))
    keep = builder.not_(both(missed(*es), nz))
    entry = builder.block
    edges = builder.append_basic_block("tri4_edges")
    exact = builder.append_basic_block("tri4_exact")
    rest = builder.append_basic_block("tri4_rest")
    done = builder.append_basic_block("tri4_done")
    builder.cbranch(any_lane(keep), edges, done)

    builder.position_at_end(edges)  # a lane is kept: is one of its edge functions 0?
    builder.cbranch(any_lane(builder.and_(keep, builder.not_(nz))), exact, rest)

    builder.position_at_end(exact)  # difference_of_products: the rounding errors' difference
    split = const(_SPLIT)

    def two_product_err(a, b):
        pr = builder.fmul(a, b)
        ca = builder.fmul(split, a)
        ah = builder.fsub(ca, builder.fsub(ca, a))
        al = builder.fsub(a, ah)
        cb = builder.fmul(split, b)
        bh = builder.fsub(cb, builder.fsub(cb, b))
        bl = builder.fsub(b, bh)
        return add(builder.fsub(builder.fmul(ah, bh), pr), builder.fmul(ah, bl),
                   builder.fmul(al, bh), builder.fmul(al, bl))

    fixed = [builder.select(z, builder.fsub(two_product_err(a, b), two_product_err(c, d)), e)
             for z, e, (a, b, c, d) in zip(exact_zero, es, products)]
    keep_fixed = builder.not_(missed(*fixed))
    builder.branch(rest)

    builder.position_at_end(rest)
    phis = []
    for plain, fix in zip(es + [keep], fixed + [keep_fixed]):
        phi = builder.phi(plain.type)
        phi.add_incoming(plain, edges)
        phi.add_incoming(fix, exact)
        phis.append(phi)
    e0, e1, e2, kept = phis
    det = add(e0, e1, e2)
    azs, bzs, czs = (builder.fmul(sz, z) for z in zs)
    tsc = add(builder.fmul(e0, azs), builder.fmul(e1, bzs), builder.fmul(e2, czs))
    thr = builder.fmul(t_limit, det)
    beyond = builder.select(cmp("<", det, zero),
                            either(cmp(">=", tsc, zero), cmp("<=", tsc, thr)),
                            either(cmp("<=", tsc, zero), cmp(">=", tsc, thr)))
    inv_det = builder.fdiv(const(1.0), det)
    t = builder.fmul(tsc, inv_det)
    fabs = builder.module.declare_intrinsic("llvm.fabs.v4f64", (), ir.FunctionType(v4d, [v4d]))

    def absmax(*vs):  # numba's max(): left to right, v if v > acc else acc
        acc = builder.call(fabs, [vs[0]])
        for x in vs[1:]:
            v = builder.call(fabs, [x])
            acc = builder.select(cmp(">", v, acc), v, acc)
        return acc

    g2, g3, g5 = (const(gamma.py_func(n)) for n in (2, 3, 5))
    max_zt = absmax(azs, bzs, czs)  # t_error_bound, term by term
    delta_z = mul(g3, max_zt)
    max_xt = absmax(axs, bxs, cxs)
    max_yt = absmax(ays, bys, cys)
    delta_x = mul(g5, add(max_xt, max_zt))
    delta_y = mul(g5, add(max_yt, max_zt))
    delta_e = mul(const(2.0), add(mul(g2, max_xt, max_yt), mul(delta_y, max_xt),
                                  mul(delta_x, max_yt)))
    max_e = absmax(e0, e1, e2)
    dt = mul(const(3.0), add(mul(g3, max_e, max_zt), mul(delta_e, max_zt), mul(delta_z, max_e)),
             builder.call(fabs, [inv_det]))
    faces = builder.load(builder.bitcast(
        builder.gep(idx.data, [builder.mul(p, ir.Constant(i64, 4))]), v4i.as_pointer()), align=4)
    hit = both(kept, either(cmp(">", det, zero), cmp("<", det, zero)), builder.not_(beyond),
               cmp(">", t, dt), builder.icmp_signed(">=", faces, ir.Constant(v4i, [0] * 4)))
    t_hit = builder.select(hit, t, const(INF))

    def better(a, b):  # the nearer, of equal t the lower face
        (ta, fa, qa), (tb, fb, qb) = a, b
        c = builder.or_(cmp("<", ta, tb),
                        builder.and_(cmp("==", ta, tb), builder.icmp_signed("<", fa, fb)))
        return builder.select(c, ta, tb), builder.select(c, fa, fb), builder.select(c, qa, qb)

    lanes = [(builder.extract_element(t_hit, ir.Constant(i32, k)),
              builder.extract_element(faces, ir.Constant(i32, k)), ir.Constant(i32, k))
             for k in range(4)]
    t_best, _, q_best = better(better(lanes[0], lanes[1]), better(lanes[2], lanes[3]))
    found = cmp("<", t_best, ir.Constant(dbl, INF))

    def lane_of(v):  # the chosen lane's value, 0 if none
        return builder.select(found, builder.extract_element(v, q_best), ir.Constant(dbl, 0.0))

    got = (t_best, lane_of(builder.fmul(e1, inv_det)), lane_of(builder.fmul(e2, inv_det)),
           lane_of(dt), builder.select(found, builder.zext(q_best, i64), ir.Constant(i64, -1)))
    builder.branch(done)

    builder.position_at_end(done)
    none = (ir.Constant(dbl, INF), ir.Constant(dbl, 0.0), ir.Constant(dbl, 0.0),
            ir.Constant(dbl, 0.0), ir.Constant(i64, -1))
    values = []
    for a, b in zip(got, none):
        phi = builder.phi(a.type)
        phi.add_incoming(a, rest)
        phi.add_incoming(b, entry)
        values.append(phi)
    return context.make_tuple(builder, signature.return_type, values)


if numba.config.DISABLE_JIT:
    _tri4_closest = _tri4_closest_python
else:
    @intrinsic
    def _tri4_closest(typingctx, tri_verts, tri_index, p, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                      t_limit):
        """`_tri4_closest_python` in SIMD lanes (`_tri4_codegen`). Needs float64
        C-contiguous (P, 9, 4) packets and their int32 faces."""
        if not (isinstance(tri_verts, numba.types.Array) and tri_verts.dtype == numba.types.float64
                and tri_verts.ndim == 3 and tri_verts.layout == "C"
                and isinstance(tri_index, numba.types.Array)
                and tri_index.dtype == numba.types.int32 and tri_index.layout == "C"):
            return None
        f64 = numba.types.float64
        ret = numba.types.Tuple((f64, f64, f64, f64, numba.types.int64))
        return (ret(tri_verts, tri_index, p, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_limit),
                _tri4_codegen)


@inline_scalar
def _wins_tie(tri_index, slot, best_slot):
    """At equal t, does triangle slot beat the closest hit so far (best_slot)? The lower
    face does; a packet's padding lane (face -1) never; against "no hit yet", as the
    walk was told (TIES_WIN or TIES_LOSE)."""
    face = tri_index[slot]
    if face < 0 or best_slot == TIES_LOSE:
        return False
    return best_slot == TIES_WIN or face < tri_index[best_slot]


@inline_scalar
def _leaf_closest(tri_verts, tri_index, leaf, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                  best_t, best_slot, best_b1, best_b2, t_cull):
    """Test the triangles of leaf ref `leaf` (< 0) against one ray, a packet of 4 at a
    time (`_tri4_closest`). Returns the closest hit so far (t, slot, b1, b2), the
    distance boxes are culled beyond (t_cull: that t plus its error bound δt) and the
    number of triangles the leaf holds. A hit at the same t as the closest wins if its
    face is lower (`_wins_tie`); the limit is widened (TIE_WIDEN) so that such a hit is
    not cut off by rounding."""
    r = ~leaf
    start = r >> LEAF_BITS
    cnt = (r & ((1 << LEAF_BITS) - 1)) + 1
    for p in range(start >> 2, (start + cnt + 3) >> 2):
        t, b1, b2, dt, q = _tri4_closest(tri_verts, tri_index, p, kx, ky, kz, okx, oky, okz,
                                         sx, sy, sz, best_t * TIE_WIDEN)
        if q >= 0 and (t < best_t or (t == best_t and _wins_tie(tri_index, 4 * p + q,
                                                                 best_slot))):
            best_t = t
            best_slot = 4 * p + q
            best_b1 = b1
            best_b2 = b2
            t_cull = t + dt
    return best_t, best_slot, best_b1, best_b2, t_cull, cnt


@inline_scalar
def _leaf_any(tri_verts, tri_index, leaf, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_max):
    """Does the ray hit a triangle of leaf ref `leaf` with t < t_max? The packets as in
    `_leaf_closest`, stopping at the first hit. Returns (hit, triangles the leaf holds)."""
    r = ~leaf
    start = r >> LEAF_BITS
    cnt = (r & ((1 << LEAF_BITS) - 1)) + 1
    for p in range(start >> 2, (start + cnt + 3) >> 2):
        t, _, _, _, _ = _tri4_closest(tri_verts, tri_index, p, kx, ky, kz, okx, oky, okz,
                                      sx, sy, sz, t_max * TIE_WIDEN)
        if t < t_max:
            return True, cnt
    return False, cnt


@inline_scalar
def _leaf_record(tri_verts, tri_index, leaf, f, g, b):
    """`_leaf_closest` for the ray whose record starts at b in f and g (`_setup_records`)."""
    best_t, best_slot, best_b1, best_b2, t_cull, cnt = _leaf_closest(
        tri_verts, tri_index, leaf, g[b + 6], g[b + 7], g[b + 8], f[b + 9], f[b + 10], f[b + 11],
        f[b + 6], f[b + 7], f[b + 8], f[b + 12], g[b + 9], f[b + 13], f[b + 14], f[b + 15])
    f[b + 12] = best_t
    f[b + 13] = best_b1
    f[b + 14] = best_b2
    f[b + 15] = t_cull
    g[b + 9] = best_slot
    return cnt


@scalar
def _ray_setup(ox, oy, oz, dx, dy, dz):
    kx, ky, kz, sx, sy, sz = _shear(dx, dy, dz)
    okx = _pick3(ox, oy, oz, kx)
    oky = _pick3(ox, oy, oz, ky)
    okz = _pick3(ox, oy, oz, kz)
    return kx, ky, kz, sx, sy, sz, okx, oky, okz


@inline_scalar
def mesh_closest(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                 mesh_id, ox, oy, oz, dx, dy, dz, t_max, ties_win, t_cull):
    """Closest hit of a ray with mesh `mesh_id` of the packed arrays.

    Returns (t, tri, b1, b2, n_box_tests, n_tri_tests, t_cull); tri is the original face
    index within the mesh, t = inf and tri = -1 on a miss (0 < t < t_max; t = t_max too
    when `ties_win`). Of faces hit at the same t, the lowest (docs/bvh.md, "Ties"): boxes
    are culled only beyond t_cull, the closest t plus its error bound (given as t_max
    plus the error bound of the hit that set t_max, returned as that of the hit found).
    """
    width = node_bounds.shape[2]
    ix, iy, iz, nx, ny, nz, fx, fy, fz = _slab_setup(dx, dy, dz)
    kx, ky, kz, sx, sy, sz, okx, oky, okz = _ray_setup(ox, oy, oz, dx, dy, dz)
    st_key = _new_key_stack()
    n_box = 0
    n_tri = 0
    best_t = t_max
    best_slot = TIES_WIN if ties_win else TIES_LOSE
    best_b1 = 0.0
    best_b2 = 0.0
    if tri_offset[mesh_id + 1] == tri_offset[mesh_id]:
        return INF, -1, 0.0, 0.0, 0, 0, t_cull
    sp = 0
    ref = node_offset[mesh_id]
    while True:
        if ref >= 0 and width == 4:
            # all four boxes at once; the nearest hit child is visited next without a
            # trip through the stack, the other hits are pushed far to near
            n_box += 4
            nearest, h = _sort_push4(node_child, ref, st_key, sp, *_box4(
                node_bounds, ref, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_cull))
            if h > 0:
                ref = nearest
                sp += h - 1
                continue
        elif ref >= 0:
            base = sp
            n_box += width
            for j in range(width):
                tn = _slab(node_bounds, ref, j, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_cull)
                if tn < INF:
                    # insert keeping the segment sorted, nearest on top
                    key = _entry_key(tn, node_child[ref, j])
                    p = sp
                    while p > base and st_key[p - 1] < key:
                        st_key[p] = st_key[p - 1]
                        p -= 1
                    st_key[p] = key
                    sp += 1
        elif ref < 0:
            best_t, best_slot, best_b1, best_b2, t_cull, cnt = _leaf_closest(
                tri_verts, tri_index, ref, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                best_t, best_slot, best_b1, best_b2, t_cull)
            n_tri += cnt
        found, ref, sp = _pop_key(st_key, sp, 0, _cut_key(t_cull))
        if not found:
            break
    if best_slot < 0:
        return INF, -1, 0.0, 0.0, n_box, n_tri, t_cull
    return best_t, tri_index[best_slot], best_b1, best_b2, n_box, n_tri, t_cull


@inline_scalar
def mesh_any(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
             mesh_id, ox, oy, oz, dx, dy, dz, t_max):
    """Does the ray hit mesh `mesh_id` with 0 < t < t_max? (hit, n_box_tests, n_tri_tests)
    Boxes are culled beyond t_max widened (`_slab`, `_box4`) as in `mesh_closest`, so
    that single rays, packets and closest hits agree on a triangle just before t_max in
    a box entered just after it."""
    width = node_bounds.shape[2]
    ix, iy, iz, nx, ny, nz, fx, fy, fz = _slab_setup(dx, dy, dz)
    kx, ky, kz, sx, sy, sz, okx, oky, okz = _ray_setup(ox, oy, oz, dx, dy, dz)
    st_ref = _new_stack_i32()
    n_box = 0
    n_tri = 0
    scratch = STACK_SIZE - 1
    if tri_offset[mesh_id + 1] == tri_offset[mesh_id]:
        return False, 0, 0
    st_ref[0] = node_offset[mesh_id]
    sp = 1
    while sp > 0:
        sp -= 1
        ref = st_ref[sp]
        if ref >= 0 and width == 4:
            n_box += 4
            t0, t1, t2, t3 = _box4(node_bounds, ref, nx, ny, nz, fx, fy, fz,
                                   ox, oy, oz, ix, iy, iz, t_max)
            h0 = t0 < INF
            h1 = t1 < INF
            h2 = t2 < INF
            h3 = t3 < INF
            p = sp
            st_ref[p if h0 else scratch] = node_child[ref, 0]
            p += int(h0)
            st_ref[p if h1 else scratch] = node_child[ref, 1]
            p += int(h1)
            st_ref[p if h2 else scratch] = node_child[ref, 2]
            p += int(h2)
            st_ref[p if h3 else scratch] = node_child[ref, 3]
            sp = p + int(h3)
        elif ref >= 0:
            n_box += width
            for j in range(width):
                tn = _slab(node_bounds, ref, j, nx, ny, nz, fx, fy, fz, ox, oy, oz, ix, iy, iz, t_max)
                if tn < INF:
                    st_ref[sp] = node_child[ref, j]
                    sp += 1
        else:
            hit, cnt = _leaf_any(tri_verts, tri_index, ref, kx, ky, kz, okx, oky, okz,
                                 sx, sy, sz, t_max)
            n_tri += cnt
            if hit:
                return True, n_box, n_tri
    return False, n_box, n_tri


# Rays go as a packet when each direction is this close to the first one's (and in its
# octant): 18°, which admits the shadow rays from one point to a row of a plane light's
# samples (docs/bvh.md, "Shadow rays in packets"); camera rays are far closer.
PACKET_COS = 0.95
# ... and their origins are equal, or (rays of finite t_max: shadow rays from
# neighbouring points to one light) within this fraction of the first ray's t_max.
PACKET_REACH = 0.01


@scalar
def _coherent(origins, directions, t_max, r0):
    """May rays r0 .. r0 + PACKET - 1 share one traversal? Same direction signs, directions
    within PACKET_COS of the first, origins equal (a pinhole camera, the shadow rays of
    one point to the samples of a plane light) or, when the first ray's t_max is finite,
    within PACKET_REACH of it times that t_max (shadow rays of nearby points to one
    light). Only a question of speed: a packet finds each ray's own hits."""
    reach = PACKET_REACH * t_max[r0] if t_max[r0] < INF else 0.0
    for q in range(1, PACKET):
        r = r0 + q
        gap = 0.0
        for k in range(3):
            if (directions[r, k] < 0.0) != (directions[r0, k] < 0.0):
                return False
            gap += (origins[r, k] - origins[r0, k]) ** 2
        if not gap <= reach * reach:  # (0 <= 0 for equal origins)
            return False
        dot = (directions[r, 0] * directions[r0, 0] + directions[r, 1] * directions[r0, 1]
               + directions[r, 2] * directions[r0, 2])
        n2 = (directions[r, 0] ** 2 + directions[r, 1] ** 2 + directions[r, 2] ** 2) * (
            directions[r0, 0] ** 2 + directions[r0, 1] ** 2 + directions[r0, 2] ** 2)
        if not (dot > 0.0 and dot * dot >= PACKET_COS * PACKET_COS * n2):
            return False
    return True


@inline_scalar
def _setup_box_record(f, g, b, ox, oy, oz, dx, dy, dz, t_max):
    """What `_box4_packet` reads of one ray's record (entries b.. of f and g): origin,
    inverse direction, near and far planes, closest hit so far (f[b + 12]) and the
    distance its boxes are culled beyond (f[b + 15]: that t plus its error bound)."""
    ix, iy, iz, nx, ny, nz, fx, fy, fz = _slab_setup(dx, dy, dz)
    f[b + 0] = ox
    f[b + 1] = oy
    f[b + 2] = oz
    f[b + 3] = ix
    f[b + 4] = iy
    f[b + 5] = iz
    f[b + 12] = t_max
    f[b + 15] = t_max
    g[b + 0] = nx
    g[b + 1] = ny
    g[b + 2] = nz
    g[b + 3] = fx
    g[b + 4] = fy
    g[b + 5] = fz


@inline_scalar
def _setup_record(f, g, b, ox, oy, oz, dx, dy, dz, t_max):
    """The per-ray constants of one ray in the records f (float) and g (int) of
    `_packet_walk` and `_closest_lanes`, 16 entries per ray from b: those of
    `_setup_box_record`, the triangle test's shear, and the closest hit (t, b1, b2
    and t_cull in f, the triangle slot in g)."""
    _setup_box_record(f, g, b, ox, oy, oz, dx, dy, dz, t_max)
    kx, ky, kz, sx, sy, sz, okx, oky, okz = _ray_setup(ox, oy, oz, dx, dy, dz)
    f[b + 6] = sx
    f[b + 7] = sy
    f[b + 8] = sz
    f[b + 9] = okx
    f[b + 10] = oky
    f[b + 11] = okz
    f[b + 13] = 0.0
    f[b + 14] = 0.0
    g[b + 6] = kx
    g[b + 7] = ky
    g[b + 8] = kz
    g[b + 9] = TIES_LOSE


@inline_scalar
def _setup_records(f, g, origins, directions, t_max, r0):
    """`_setup_record` for rays r0 .. r0 + PACKET - 1, ray q's record from 16 q."""
    for q in range(PACKET):
        r = r0 + q
        _setup_record(f, g, 16 * q, origins[r, 0], origins[r, 1], origins[r, 2],
                      directions[r, 0], directions[r, 1], directions[r, 2], t_max[r])


CONE = 16 * PACKET  # f[CONE .. CONE + 5]: the packet's cone (`_set_cone`)


@inline_scalar
def _set_cone(f, g):
    """Do the PACKET rays of records f, g leave one origin in one octant (camera rays)?
    If so, f[CONE ..] gets the bounds of their inverse directions, per axis the
    smallest and the largest, and the answer is True: `_box4_packet` can then test a
    node's boxes once for the cone they span instead of once per ray."""
    same = True
    for q in range(1, PACKET):
        b = 16 * q
        for k in range(3):
            same = same and f[b + k] == f[k] and g[b + k] == g[k]
    for k in range(3):
        lo = f[3 + k]
        hi = f[3 + k]
        for q in range(1, PACKET):
            x = f[16 * q + 3 + k]
            lo = x if x < lo else lo
            hi = x if x > hi else hi
        f[CONE + k] = lo
        f[CONE + 3 + k] = hi
    return same


@inline_scalar
def _box4_packet(node_bounds, node_child, ref, f, g, active, cone):
    """Entry distance of the nearest of the packet's `active` rays (a bit mask over the
    PACKET rays of records f, g) into each of the four child boxes of node `ref` (inf
    where they all miss), and which of them enter each child: bits 4 j .. 4 j + 3 of
    the last value hold child j's mask. With a `cone` (`_set_cone`), a node whose
    children are all inner nodes has its boxes tested once for the cone: a lower bound
    of each entry distance, and every active ray is taken to enter a box the cone
    enters; the boxes of leaves are tested per ray, so that rays test only the leaves
    they enter (docs/bvh.md, "Ray packets")."""
    if cone and ((node_child[ref, 0] >= 0) & (node_child[ref, 1] >= 0)
                 & (node_child[ref, 2] >= 0) & (node_child[ref, 3] >= 0)):
        t0, t1, t2, t3 = _box4_cone(node_bounds, ref, g[0], g[1], g[2], g[3], g[4], g[5],
                                    f[0], f[1], f[2], f[CONE], f[CONE + 1], f[CONE + 2],
                                    f[CONE + 3], f[CONE + 4], f[CONE + 5],
                                    _packet_cull(f, active))
        masks = (int(t0 < INF) | int(t1 < INF) << 4 | int(t2 < INF) << 8
                 | int(t3 < INF) << 12) * active
        return t0, t1, t2, t3, masks
    c0 = INF
    c1 = INF
    c2 = INF
    c3 = INF
    masks = 0
    for q in range(PACKET):
        b = 16 * q
        t0, t1, t2, t3 = _box4(node_bounds, ref, g[b], g[b + 1], g[b + 2],
                               g[b + 3], g[b + 4], g[b + 5], f[b], f[b + 1], f[b + 2],
                               f[b + 3], f[b + 4], f[b + 5], f[b + 15])
        on = (active >> q) & 1
        t0 = t0 if on else INF
        t1 = t1 if on else INF
        t2 = t2 if on else INF
        t3 = t3 if on else INF
        masks |= ((int(t0 < INF) | int(t1 < INF) << 4 | int(t2 < INF) << 8
                   | int(t3 < INF) << 12) << q)
        c0 = t0 if t0 < c0 else c0
        c1 = t1 if t1 < c1 else c1
        c2 = t2 if t2 < c2 else c2
        c3 = t3 if t3 < c3 else c3
    return c0, c1, c2, c3, masks


@inline_scalar
def _packet_cull(f, active):
    """The farthest cull distance (closest hit plus its error bound) among the packet's
    `active` rays: a subtree they enter beyond it holds nothing closer for any of them."""
    worst = 0.0
    for q in range(PACKET):
        t = f[16 * q + 15] if (active >> q) & 1 else 0.0
        worst = t if t > worst else worst
    return worst


@inline_scalar
def _packet_limit(f, active):
    """`_packet_cull` widened for ties, as `_cut_key` widens its limit."""
    return _packet_cull(f, active) * TIE_WIDEN


@inline_scalar
def _push_masks(st_mask, sp, scratch, h, m1, m2, m3):
    """The masks of the children `_push_sorted` pushes from stack size sp, at the
    same places."""
    p1, p2, p3 = _push_slots(sp, scratch, h)
    st_mask[p3] = m3
    st_mask[p2] = m2
    st_mask[p1] = m1


@inline_scalar
def _pop_masked(st_t, st_ref, st_mask, sp, f):
    """`_pop_key` for a packet (whose stack holds distances, refs and masks): an entry
    is dropped when it lies beyond the cull distance (closest hit plus its error bound,
    `_packet_limit`) of every ray that entered it. Returns (found, ref, its rays, new
    stack size)."""
    while sp > 0:
        sp -= 1
        if st_t[sp] < _packet_limit(f, st_mask[sp]):
            return True, st_ref[sp], st_mask[sp], sp
    return False, -1, 0, sp


@inline_scalar
def _rays_to_trace(t_max, r0):
    """The mask of the packet's rays with room for a hit (t_max > 0; not NaN)."""
    active = 0
    for q in range(PACKET):
        active |= int(t_max[r0 + q] > 0.0) << q
    return active


@inline_scalar
def _packet_step(node_bounds, node_child, ref, f, g, active, st_t, st_ref, st_mask, sp, cone):
    """One node of a packet's walk: test its four boxes against the `active` rays; if
    any is hit, push the hit children but the nearest, far to near, each with the mask
    of the rays that hit it, and return (True, the nearest child, its mask, the new
    stack size); else (False, ref, active, sp). `cone`: as in `_box4_packet`."""
    c0, c1, c2, c3, masks = _box4_packet(node_bounds, node_child, ref, f, g, active, cone)
    _, k1, k2, k3, j0, j1, j2, j3, h = _order4(c0, c1, c2, c3)
    if h == 0:
        return False, ref, active, sp
    scratch = STACK_SIZE - 1
    _push_masks(st_mask, sp, scratch, h, (masks >> (4 * j1)) & 15,
                (masks >> (4 * j2)) & 15, (masks >> (4 * j3)) & 15)
    ref, sp = _push_sorted(node_child, ref, st_t, st_ref, sp, scratch,
                           h, k1, k2, k3, j0, j1, j2, j3)
    return True, ref, (masks >> (4 * j0)) & 15, sp


@inline_scalar
def _packet_walk(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id,
                 f, g, active, first_hit, cone):
    """`mesh_closest` for the PACKET rays of the records f, g at once (docs/bvh.md, "Ray
    packets"): one walk of the tree; a node's four boxes are tested against every ray
    (independent chains, so the tests overlap), a child is entered when any ray hits
    it, at the smallest entry distance, and carries the mask of the rays that hit it:
    only those rays' results count in its children's box tests, and only they test its
    leaves, each with its own closest t. `active` is the mask of the rays to trace.
    Each ray's closest hit is left in its record (t, b1, b2, slot), and the number of
    triangles it tested in g[16 q + 13]; the hits of `mesh_closest`, ties included (a
    record's slot starts as TIES_LOSE or TIES_WIN), but for the limit of docs/bvh.md,
    "Ties". With `first_hit` it is `mesh_any` for the packet: a ray leaves the packet
    at its first hit (the t_max of its record becomes 0, so `_pop_masked` drops the
    entries only it still needed), and the walk ends when every ray has hit. With
    `cone` (`_set_cone` said the rays share an origin and wrote their cone), nodes above
    the leaves are tested once for the cone (`_box4_packet`); the renderer passes False.
    Returns (the box tests of each ray: all four are tested at every node the packet
    visits; with `first_hit`, the mask of the rays that hit)."""
    st_ref = _new_stack_i32()
    st_t = _new_stack_f64()
    st_mask = _new_stack_i32()
    n_box = 0
    hit = 0
    for q in range(PACKET):
        g[16 * q + 13] = 0
    todo = active
    if tri_offset[mesh_id + 1] > tri_offset[mesh_id] and active != 0:
        sp = 0
        ref = node_offset[mesh_id]
        while True:
            if ref >= 0:
                n_box += 4
                entered, ref, active, sp = _packet_step(node_bounds, node_child, ref, f, g,
                                                        active, st_t, st_ref, st_mask, sp, cone)
                if entered:
                    continue
            else:
                for q in range(PACKET):
                    if not (active >> q) & 1:
                        continue
                    b = 16 * q
                    if not first_hit:
                        g[b + 13] += _leaf_record(tri_verts, tri_index, ref, f, g, b)
                        continue
                    blocked, cnt = _leaf_any(tri_verts, tri_index, ref, g[b + 6], g[b + 7],
                                             g[b + 8], f[b + 9], f[b + 10], f[b + 11],
                                             f[b + 6], f[b + 7], f[b + 8], f[b + 12])
                    g[b + 13] += cnt
                    if blocked:
                        hit |= 1 << q
                        f[b + 12] = 0.0
                        f[b + 15] = 0.0
                if hit == todo:  # (only with first_hit: todo != 0)
                    break
            found, ref, active, sp = _pop_masked(st_t, st_ref, st_mask, sp, f)
            if not found:
                break
            active &= ~hit  # a popped entry holds a ray still looking (_pop_masked)
    return n_box, hit


@inline_scalar
def _closest_packet(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                    mesh_id, origins, directions, t_max, r0, t_out, tri_out, boxes, tris):
    """`_packet_walk` for rays r0 .. r0 + PACKET - 1 of the batch."""
    f = _new_stack_f64()   # per ray q: f[16 q + ...] ox oy oz ix iy iz sx sy sz okx oky okz best_t b1 b2 t_cull
    g = _new_stack_i32()   # per ray q: g[16 q + ...] nx ny nz fx fy fz kx ky kz best_slot . . . n_tri
    _setup_records(f, g, origins, directions, t_max, r0)
    n_box, _ = _packet_walk(node_bounds, node_child, tri_verts, tri_index, node_offset,
                            tri_offset, mesh_id, f, g, _rays_to_trace(t_max, r0), False,
                            _set_cone(f, g))
    for q in range(PACKET):
        r = r0 + q
        b = 16 * q
        slot = g[b + 9]
        if slot < 0:
            t_out[r] = INF
            tri_out[r] = -1
        else:
            t_out[r] = f[b + 12]
            tri_out[r] = tri_index[slot]
        boxes[r] = n_box
        tris[r] = g[b + 13]


@inline_scalar
def _write_result(f, g, b, tri_index, r, t_out, tri_out, boxes, tris):
    """Ray r's closest hit (t, face, or inf and -1) and counts, from its record at b."""
    slot = g[b + 9]
    t_out[r] = INF if slot < 0 else f[b + 12]
    tri_out[r] = -1 if slot < 0 else tri_index[slot]
    boxes[r] = g[b + 12]
    tris[r] = g[b + 13]


@inline_scalar
def _start_lane(f, g, q, origins, directions, t_max, r, root):
    """Lane q of `_closest_lanes` takes ray r: its record at 16 q, at the root, with an
    empty stack and no tests counted yet."""
    b = 16 * q
    _setup_record(f, g, b, origins[r, 0], origins[r, 1], origins[r, 2],
                  directions[r, 0], directions[r, 1], directions[r, 2], t_max[r])
    g[b + 10] = root
    g[b + 11] = q * STACK_SIZE
    g[b + 12] = 0
    g[b + 13] = 0
    g[b + 14] = r


def _prefetch_ref_python(node_bounds, tri_verts, ref):
    """Without the JIT a prefetch does nothing."""


# LLVM names an intrinsic after its pointer type: `ptr` (p0) since LLVM 17's opaque
# pointers, `i8*` (p0i8) in the LLVM of older llvmlites
_PREFETCH = "llvm.prefetch." + ("p0" if llvmlite_binding.llvm_version_info[0] >= 17 else "p0i8")

if numba.config.DISABLE_JIT:
    _prefetch_ref = _prefetch_ref_python
else:
    @intrinsic
    def _prefetch_ref(typingctx, node_bounds, tri_verts, ref):
        """Ask the caches for what a visit of `ref` reads first: the node's boxes (96
        bytes) or its leaf's first triangle packet (the first 192 of 288 bytes), three
        cache lines from their start. A prefetch never faults and changes no value."""
        if not (_float32_boxes(node_bounds) and isinstance(tri_verts, numba.types.Array)
                and tri_verts.dtype == numba.types.float64 and tri_verts.ndim == 3
                and tri_verts.layout == "C"):
            return None
        sig = numba.types.void(node_bounds, tri_verts, ref)

        def codegen(context, builder, signature, args):
            i8p, i32, i64 = ir.IntType(8).as_pointer(), ir.IntType(32), ir.IntType(64)
            nodes = context.make_array(signature.args[0])(context, builder, value=args[0])
            packets = context.make_array(signature.args[1])(context, builder, value=args[1])
            r = context.cast(builder, args[2], signature.args[2], numba.types.int64)
            node = builder.gep(nodes.data, [builder.mul(r, ir.Constant(i64, 6 * 4))])
            packet = builder.ashr(builder.not_(r), ir.Constant(i64, LEAF_BITS + 2))
            leaf = builder.gep(packets.data, [builder.mul(packet, ir.Constant(i64, 9 * 4))])
            at = builder.select(builder.icmp_signed(">=", r, ir.Constant(i64, 0)),
                                builder.bitcast(node, i8p), builder.bitcast(leaf, i8p))
            fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
            prefetch = builder.module.declare_intrinsic(_PREFETCH, (), fnty)
            for line in range(3):  # (read, keep in every level, data)
                builder.call(prefetch, [builder.gep(at, [ir.Constant(i64, 64 * line)]),
                                        ir.Constant(i32, 0), ir.Constant(i32, 3),
                                        ir.Constant(i32, 1)])
            return context.get_dummy_value()
        return sig, codegen


@scalar  # not inlined: compiled once for both batch kernels (docs/bvh.md, "Inlining")
def _closest_lanes(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                   mesh_id, origins, directions, t_max, rays, count, t_out, tri_out, boxes,
                   tris):
    """`mesh_closest` for the independent rays rays[0 .. count - 1] (docs/bvh.md,
    "Interleaved traversal"): PACKET lanes each walk one ray on a stack of their own,
    and take one step (a node or a leaf) in turn. One ray's walk is a chain of
    dependent loads and compares that keeps the CPU waiting; the steps of different
    rays do not depend on each other, so the CPU overlaps them, and their cache misses
    too. A lane whose ray is done writes its result and takes the next ray, so PACKET
    walks overlap until the last rays. A lane prefetches the node or leaf it will visit
    at its next turn, which the other lanes' steps give time to arrive. The hits and
    counts are those of `mesh_closest` (the same tests in the same order for each ray)."""
    f = _new_stack_f64()   # lane q: f[16 q + ...] ox oy oz ix iy iz sx sy sz okx oky okz best_t b1 b2 t_cull
    g = _new_stack_i32()   # lane q: g[16 q + ...] nx .. kz best_slot ref sp n_box n_tri ray
    st_key = _new_lane_key_stacks()  # lane q's stack: entries q STACK_SIZE .. (q + 1) STACK_SIZE - 1
    root = node_offset[mesh_id]
    if tri_offset[mesh_id + 1] == tri_offset[mesh_id]:
        for k in range(count):
            r = rays[k]
            t_out[r] = INF
            tri_out[r] = -1
            boxes[r] = 0
            tris[r] = 0
        return
    active = 0
    taken = 0
    for q in range(min(PACKET, count)):
        _start_lane(f, g, q, origins, directions, t_max, rays[q], root)
        active |= 1 << q
        taken += 1
    while active != 0:
        for q in range(PACKET):
            if not (active >> q) & 1:
                continue
            b = 16 * q
            ref = g[b + 10]
            sp = g[b + 11]
            if ref >= 0:
                g[b + 12] += 4
                nearest, h = _sort_push4(node_child, ref, st_key, sp, *_box4(
                    node_bounds, ref, g[b], g[b + 1], g[b + 2], g[b + 3], g[b + 4], g[b + 5],
                    f[b], f[b + 1], f[b + 2], f[b + 3], f[b + 4], f[b + 5], f[b + 15]))
                if h > 0:
                    _prefetch_ref(node_bounds, tri_verts, nearest)
                    g[b + 10] = nearest
                    g[b + 11] = sp + h - 1
                    continue
            else:
                g[b + 13] += _leaf_record(tri_verts, tri_index, ref, f, g, b)
            found, ref, sp = _pop_key(st_key, sp, q * STACK_SIZE, _cut_key(f[b + 15]))
            if found:
                _prefetch_ref(node_bounds, tri_verts, ref)
                g[b + 10] = ref
                g[b + 11] = sp
                continue
            # the ray is done: the lane writes its result and takes the next ray
            _write_result(f, g, b, tri_index, g[b + 14], t_out, tri_out, boxes, tris)
            if taken < count:
                _start_lane(f, g, q, origins, directions, t_max, rays[taken], root)
                taken += 1
            else:
                active &= ~(1 << q)


# ---------------------------------------------------------------- ray streams

STREAM = 64  # rays traced as one stream (`_closest_stream`)
# a stream's ray lists: one region of 4 lists (one per child) of up to STREAM rays for
# each level of the path being walked, and a tree is at most this deep (`_fits_stack`)
STREAM_LISTS = 4 * STREAM * ((STACK_SIZE - 2) // (WIDTH - 1) + 1)
_new_stream_records_f64 = stack_array(numba.types.float64, 16 * STREAM)
_new_stream_records_i32 = stack_array(numba.types.int32, 16 * STREAM)
_new_stream_lists_i32 = stack_array(numba.types.int32, STREAM_LISTS)
_new_stream_lists_f64 = stack_array(numba.types.float64, STREAM_LISTS)
_new_stream_stack = stack_array(numba.types.int32, 4 * STACK_SIZE)
_new_planes = stack_array(numba.types.float64, 24)


@inline_scalar
def _planes_minus_origin(bounds, node, ox, oy, oz, planes):
    """planes[4 k + j] = plane k (lo x, y, z, hi x, y, z) of child j of `node` minus the
    origin's coordinate on that axis, as `_box4` computes it for each ray."""
    for j in range(4):
        planes[j] = np.float64(bounds[node, 0, j]) - ox
        planes[4 + j] = np.float64(bounds[node, 1, j]) - oy
        planes[8 + j] = np.float64(bounds[node, 2, j]) - oz
        planes[12 + j] = np.float64(bounds[node, 3, j]) - ox
        planes[16 + j] = np.float64(bounds[node, 4, j]) - oy
        planes[20 + j] = np.float64(bounds[node, 5, j]) - oz


@inline_scalar
def _append(ray, entry, at, q, t):
    """Write ray q and its entry distance t at list position `at`, whether it entered
    (t < inf) or not, so there is no branch: only an entry moves the list's end, by
    the 1 returned."""
    ray[at] = q
    entry[at] = t
    return np.uint64(t < INF)


@inline_scalar
def _closest_stream(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                    mesh_id, origins, directions, t_max, order, r0, count,
                    t_out, tri_out, boxes, tris):
    """`mesh_closest` for the `count` (<= STREAM) rays order[r0 ..] walking the tree as one
    stream (docs/bvh.md, "Ray streams"): the walk visits a node once for all the rays
    that entered it, tests each of them against its four child boxes, and hands each
    child the list of the rays that enter it (with their entry distances); children are
    visited nearest first by the nearest entry of any of their rays. A node is loaded
    once per stream instead of once per ray, and no ray sorts or pushes anything. When
    all the rays leave one origin, the node's planes minus that origin are computed once
    (`_box4_shared_origin`). Each ray tests every leaf it enters unless its closest hit
    so far (plus its error bound) is nearer, with `mesh_closest`'s limits and tie rule,
    so the hits are `mesh_closest`'s; only the order of the visits differs (and so,
    where rounding defeats the error bound, docs/bvh.md "Ties", the face found)."""
    f = _new_stream_records_f64()  # ray q's record from 16 q, as `_setup_record`
    g = _new_stream_records_i32()
    ray = _new_stream_lists_i32()  # the lists: ray q (its record) ...
    entry = _new_stream_lists_f64()  # ... and where it entered the list's node
    stack = _new_stream_stack()  # 4 per entry: node ref, list start, list length, lists' end
    planes = _new_planes()
    for q in range(count):
        r = order[r0 + q]
        b = 16 * q
        _setup_record(f, g, b, origins[r, 0], origins[r, 1], origins[r, 2],
                      directions[r, 0], directions[r, 1], directions[r, 2], t_max[r])
        g[b + 12] = 0
        g[b + 13] = 0
        ray[q] = q
        entry[q] = -INF
    shared = True
    octant = True
    for q in range(1, count):
        for k in range(3):
            shared = shared and f[16 * q + k] == f[k]
            octant = octant and g[16 * q + k] == g[k]
    one_way = shared and octant
    nx = g[0]
    ny = g[1]
    nz = g[2]
    fx = g[3]
    fy = g[4]
    fz = g[5]
    sp = 0
    if tri_offset[mesh_id + 1] > tri_offset[mesh_id]:
        stack[0] = node_offset[mesh_id]
        stack[1] = 0
        stack[2] = count
        stack[3] = count
        sp = 1
    while sp > 0:
        sp -= 1
        ref = stack[4 * sp]
        s = stack[4 * sp + 1]
        e = s + stack[4 * sp + 2]
        top = stack[4 * sp + 3]
        if ref < 0:
            for i in range(s, e):
                b = 16 * ray[i]
                if entry[i] < f[b + 15] * TIE_WIDEN:
                    g[b + 13] += _leaf_record(tri_verts, tri_index, ref, f, g, b)
            continue
        if shared:
            _planes_minus_origin(node_bounds, ref, f[0], f[1], f[2], planes)
        # child j's list goes to top + j c, c = the most rays it can get; the list
        # positions are unsigned, which spares each access numba's negative-index check
        c = e - s
        a0 = np.uint64(top)
        a1 = a0 + np.uint64(c)
        a2 = a1 + np.uint64(c)
        a3 = a2 + np.uint64(c)
        n0 = np.uint64(0)
        n1 = np.uint64(0)
        n2 = np.uint64(0)
        n3 = np.uint64(0)
        m0 = INF
        m1 = INF
        m2 = INF
        m3 = INF
        for i in range(np.uint64(s), np.uint64(e)):
            q = ray[i]
            b = 16 * q
            if not entry[i] < f[b + 15] * TIE_WIDEN:  # a closer hit since it entered
                continue
            g[b + 12] += 4
            if one_way:
                t0, t1, t2, t3 = _box4_shared_origin(
                    planes, nx, ny, nz, fx, fy, fz, f[b + 3], f[b + 4], f[b + 5], f[b + 15])
            elif shared:
                t0, t1, t2, t3 = _box4_shared_origin(
                    planes, g[b], g[b + 1], g[b + 2], g[b + 3], g[b + 4], g[b + 5],
                    f[b + 3], f[b + 4], f[b + 5], f[b + 15])
            else:
                t0, t1, t2, t3 = _box4(
                    node_bounds, ref, g[b], g[b + 1], g[b + 2], g[b + 3], g[b + 4], g[b + 5],
                    f[b], f[b + 1], f[b + 2], f[b + 3], f[b + 4], f[b + 5], f[b + 15])
            n0 += _append(ray, entry, a0 + n0, q, t0)
            n1 += _append(ray, entry, a1 + n1, q, t1)
            n2 += _append(ray, entry, a2 + n2, q, t2)
            n3 += _append(ray, entry, a3 + n3, q, t3)
            m0 = min(m0, t0)
            m1 = min(m1, t1)
            m2 = min(m2, t2)
            m3 = min(m3, t3)
        _, _, _, _, j0, j1, j2, j3, h = _order4(m0, m1, m2, m3)
        for k in range(h - 1, -1, -1):  # far to near: the nearest is popped next
            j = j0 if k == 0 else (j1 if k == 1 else (j2 if k == 2 else j3))
            stack[4 * sp] = node_child[ref, j]
            stack[4 * sp + 1] = top + j * c
            n = n0 if j == 0 else (n1 if j == 1 else (n2 if j == 2 else n3))
            stack[4 * sp + 2] = np.int64(n)
            stack[4 * sp + 3] = top + 4 * c
            sp += 1
    for q in range(count):
        _write_result(f, g, 16 * q, tri_index, order[r0 + q], t_out, tri_out, boxes, tris)


@scalar
def mesh_closest_brute(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                       mesh_id, ox, oy, oz, dx, dy, dz, t_max, ties_win, t_cull):
    """`mesh_closest` by testing every triangle of the mesh (the renderer's -n)."""
    kx, ky, kz, sx, sy, sz, okx, oky, okz = _ray_setup(ox, oy, oz, dx, dy, dz)
    best_t = t_max
    best_slot = TIES_WIN if ties_win else TIES_LOSE
    best_b1 = 0.0
    best_b2 = 0.0
    s = tri_offset[mesh_id]
    e = tri_offset[mesh_id + 1]
    n = 0
    for i in range(s, e):
        if tri_index[i] < 0:  # a packet's padding lane
            continue
        n += 1
        t, b1, b2, dt = _tri_test(tri_verts, i, kx, ky, kz, okx, oky, okz, sx, sy, sz, best_t)
        if t < best_t or (t == best_t and t < INF and _wins_tie(tri_index, i, best_slot)):
            best_t = t
            best_slot = i
            best_b1 = b1
            best_b2 = b2
            t_cull = t + dt
    if best_slot < 0:
        return INF, -1, 0.0, 0.0, 0, n, t_cull
    return best_t, tri_index[best_slot], best_b1, best_b2, 0, n, t_cull


@scalar
def mesh_any_brute(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                   mesh_id, ox, oy, oz, dx, dy, dz, t_max):
    """`mesh_any` by testing every triangle of the mesh."""
    kx, ky, kz, sx, sy, sz, okx, oky, okz = _ray_setup(ox, oy, oz, dx, dy, dz)
    s = tri_offset[mesh_id]
    e = tri_offset[mesh_id + 1]
    n = 0
    for i in range(s, e):
        if tri_index[i] < 0:  # a packet's padding lane
            continue
        n += 1
        t, _, _, _ = _tri_test(tri_verts, i, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_max)
        if t < t_max:
            return True, 0, n
    return False, 0, n


# ---------------------------------------------------------------- batch kernels

@scalar  # (as `_closest_lanes`)
def _closest_one_by_one(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                        mesh_id, origins, directions, t_max, r0, r1, t_out, tri_out, boxes,
                        tris):
    """`mesh_closest` for rays r0 .. r1 - 1, one after another (trees not 4 wide)."""
    for r in range(r0, r1):
        t, tri, _, _, nb, nt, _ = mesh_closest(
            node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id,
            origins[r, 0], origins[r, 1], origins[r, 2],
            directions[r, 0], directions[r, 1], directions[r, 2], t_max[r], False, t_max[r])
        t_out[r] = t
        tri_out[r] = tri
        boxes[r] = nb
        tris[r] = nt


@inline_scalar
def _closest_chunk(c, node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                   mesh_id, origins, directions, t_max, t_out, tri_out, boxes, tris):
    """Chunk c of a batch, its LANE_CHUNK rays: a group of PACKET rays that may share a
    traversal (`_coherent`) goes as a packet, the other rays through the lanes of
    `_closest_lanes`; with a tree not 4 wide, every ray alone (`_closest_one_by_one`)."""
    c0 = c * LANE_CHUNK
    c1 = min(c0 + LANE_CHUNK, origins.shape[0])
    if node_bounds.shape[2] != 4:
        _closest_one_by_one(node_bounds, node_child, tri_verts, tri_index, node_offset,
                            tri_offset, mesh_id, origins, directions, t_max, c0, c1,
                            t_out, tri_out, boxes, tris)
        return
    rays = _new_lane_list()  # the chunk's rays that go through the lanes
    m = 0
    for r0 in range(c0, c1, PACKET):
        if r0 + PACKET <= c1 and _coherent(origins, directions, t_max, r0):
            _closest_packet(node_bounds, node_child, tri_verts, tri_index, node_offset,
                            tri_offset, mesh_id, origins, directions, t_max, r0,
                            t_out, tri_out, boxes, tris)
            continue
        for r in range(r0, min(r0 + PACKET, c1)):
            rays[m] = r
            m += 1
    _closest_lanes(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                   mesh_id, origins, directions, t_max, rays, m, t_out, tri_out, boxes, tris)


@inline_scalar
def _closest_results(n):
    """The arrays of a batch's closest hits: t, face, box tests, triangle tests."""
    return np.empty(n), np.empty(n, np.int32), np.empty(n, np.int32), np.empty(n, np.int32)


@kernel
def intersect_closest_batch(origins, directions, t_max, node_bounds, node_child, tri_verts,
                            tri_index, node_offset, tri_offset, mesh_id):
    """Closest hits of n rays with one mesh: (t (n,), tri (n,) int32, box_tests (n,) int32,
    tri_tests (n,) int32). Each task of the prange takes LANE_CHUNK rays
    (`_closest_chunk`): coherent groups of PACKET rays as packets, the others through
    the lanes."""
    t_out, tri_out, boxes, tris = _closest_results(origins.shape[0])
    for c in numba.prange((origins.shape[0] + LANE_CHUNK - 1) // LANE_CHUNK):
        _closest_chunk(c, node_bounds, node_child, tri_verts, tri_index, node_offset,
                       tri_offset, mesh_id, origins, directions, t_max,
                       t_out, tri_out, boxes, tris)
    return t_out, tri_out, boxes, tris


@kernel
def intersect_closest_incoherent(origins, directions, t_max, node_bounds, node_child, tri_verts,
                                 tri_index, node_offset, tri_offset, mesh_id):
    """`intersect_closest_batch` for rays known not to be coherent (the caller says so):
    every ray goes through the lanes of `_closest_lanes`, with no test for packets
    (camera rays would go about 4× slower than as packets); with a tree not 4 wide,
    every ray alone. Not `_closest_chunk` without its packets: the packet code in the
    same kernel made the lanes 5% slower (when they were inlined), and even where LLVM
    drops it, compiling it doubled the kernel's compile time (52 s against 24)."""
    n = origins.shape[0]
    t_out, tri_out, boxes, tris = _closest_results(n)
    for c in numba.prange((n + LANE_CHUNK - 1) // LANE_CHUNK):
        c0 = c * LANE_CHUNK
        c1 = min(c0 + LANE_CHUNK, n)
        if node_bounds.shape[2] != 4:
            _closest_one_by_one(node_bounds, node_child, tri_verts, tri_index, node_offset,
                                tri_offset, mesh_id, origins, directions, t_max, c0, c1,
                                t_out, tri_out, boxes, tris)
            continue
        rays = _new_lane_list()
        for r in range(c0, c1):
            rays[r - c0] = r
        _closest_lanes(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                       mesh_id, origins, directions, t_max, rays, c1 - c0,
                       t_out, tri_out, boxes, tris)
    return t_out, tri_out, boxes, tris


@kernel
def intersect_any_batch(origins, directions, t_max, node_bounds, node_child, tri_verts,
                        tri_index, node_offset, tri_offset, mesh_id):
    """Occlusion of n rays by one mesh: (hit (n,) bool, box_tests (n,), tri_tests (n,))."""
    n = origins.shape[0]
    hit = np.empty(n, np.bool_)
    boxes = np.empty(n, np.int32)
    tris = np.empty(n, np.int32)
    for grp in numba.prange((n + PACKET - 1) // PACKET):
        r0 = grp * PACKET
        if (r0 + PACKET <= n and node_bounds.shape[2] == 4
                and _coherent(origins, directions, t_max, r0)):
            f = _new_stack_f64()
            g = _new_stack_i32()
            _setup_records(f, g, origins, directions, t_max, r0)
            nb, blocked = _packet_walk(node_bounds, node_child, tri_verts, tri_index, node_offset,
                                       tri_offset, mesh_id, f, g, _rays_to_trace(t_max, r0), True,
                                       False)
            for q in range(PACKET):
                hit[r0 + q] = (blocked >> q) & 1
                boxes[r0 + q] = nb
                tris[r0 + q] = g[16 * q + 13]
            continue
        for r in range(r0, min(r0 + PACKET, n)):
            h, nb, nt = mesh_any(
                node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id,
                origins[r, 0], origins[r, 1], origins[r, 2],
                directions[r, 0], directions[r, 1], directions[r, 2], t_max[r])
            hit[r] = h
            boxes[r] = nb
            tris[r] = nt
    return hit, boxes, tris


@kernel
def intersect_closest_brute_batch(origins, directions, t_max, node_bounds, node_child,
                                  tri_verts, tri_index, node_offset, tri_offset, mesh_id):
    """`intersect_closest_batch` by brute force (for tests and -n)."""
    n = origins.shape[0]
    t_out = np.empty(n)
    tri_out = np.empty(n, np.int32)
    boxes = np.zeros(n, np.int32)
    tris = np.empty(n, np.int32)
    for r in numba.prange(n):
        t, tri, b1, b2, nb, nt, _ = mesh_closest_brute(
            node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id,
            origins[r, 0], origins[r, 1], origins[r, 2],
            directions[r, 0], directions[r, 1], directions[r, 2], t_max[r], False, t_max[r])
        t_out[r] = t
        tri_out[r] = tri
        tris[r] = nt
    return t_out, tri_out, boxes, tris


@kernel
def intersect_closest_stream(origins, directions, t_max, node_bounds, node_child, tri_verts,
                             tri_index, node_offset, tri_offset, mesh_id, order):
    """`intersect_closest_batch` with the rays taken in `order` (a permutation of 0 .. n-1)
    as streams of STREAM rays (`_closest_stream`); results in the caller's order. The
    rays are read once and the results written once per ray, so the order costs no
    copies. For 4-wide trees (`_box4`)."""
    if node_bounds.shape[2] != 4:
        raise ValueError("ray streams walk 4-wide trees only")
    n = origins.shape[0]
    if order.shape[0] != n:
        raise ValueError("the order must list every ray once")
    t_out, tri_out, boxes, tris = _closest_results(n)
    for grp in numba.prange((n + STREAM - 1) // STREAM):
        r0 = grp * STREAM
        _closest_stream(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset,
                        mesh_id, origins, directions, t_max, order, r0, min(STREAM, n - r0),
                        t_out, tri_out, boxes, tris)
    return t_out, tri_out, boxes, tris


# ---------------------------------------------------------------- ray reordering

@scalar
def _spread3(x):
    """Spread the low 10 bits of x so that bit i lands at bit 3 i (3-D Morton code)."""
    x &= 0x3FF
    x = (x | (x << 16)) & 0x30000FF
    x = (x | (x << 8)) & 0x300F00F
    x = (x | (x << 4)) & 0x30C30C3
    x = (x | (x << 2)) & 0x9249249
    return x


@scalar
def _even_bits(m):
    """Bits 0, 2, 4 .. of m packed into bits 0, 1, 2 .. (the x of a 2-D Morton code)."""
    m &= 0x5555555555555555
    m = (m | (m >> 1)) & 0x3333333333333333
    m = (m | (m >> 2)) & 0x0F0F0F0F0F0F0F0F
    m = (m | (m >> 4)) & 0x00FF00FF00FF00FF
    m = (m | (m >> 8)) & 0x0000FFFF0000FFFF
    m = (m | (m >> 16)) & 0x00000000FFFFFFFF
    return m


@allocating_scalar
def image_order(width, height):
    """The pixels y·width + x of a width × height image in Z (Morton) order within square
    tiles of side s, the largest power of two that fits both sides, the tiles in scanline
    order (docs/bvh.md, "Ray order"). Where both sides are multiples of 2^j (2^j ≤ s),
    every aligned run of 4^j pixels in it is a 2^j × 2^j square: where both sides are
    multiples of 8, the streams of 64 camera rays of `intersect_closest_image` are 8×8
    squares, and each one's neighbours in the image come soon after it. (A side that is
    not leaves blocks cut by the image's edge, and the runs after them out of step.)
    int32, a permutation of 0 .. width·height - 1; empty unless both sides are ≥ 1."""
    if width < 1 or height < 1:
        return np.empty(0, np.int32)
    s = 1
    while 2 * s <= width and 2 * s <= height:
        s *= 2
    order = np.empty(width * height, np.int32)
    k = 0
    for ty in range(0, height, s):
        for tx in range(0, width, s):
            for m in range(s * s):
                x = tx + _even_bits(m)
                y = ty + _even_bits(m >> 1)
                if x < width and y < height:
                    order[k] = y * width + x
                    k += 1
    return order


@kernel
def ray_sort_keys(origins, directions, lo, hi):
    """30-bit Morton key of the point where each ray enters the box [lo, hi] (rays that
    miss it get the largest key). Rays entering close together visit the same nodes,
    so tracing them in key order reuses the caches (the soup's rays end soon after)."""
    n = origins.shape[0]
    keys = np.empty(n, np.uint32)
    for r in numba.prange(n):
        tn = 0.0
        tf = INF
        for k in range(3):
            inv = 1.0 / directions[r, k]
            t0 = (lo[k] - origins[r, k]) * inv
            t1 = (hi[k] - origins[r, k]) * inv
            a = t0 if t0 < t1 else t1
            b = t1 if t0 < t1 else t0
            tn = a if a > tn else tn
            tf = b if b < tf else tf
        if not (tn <= tf):
            keys[r] = 0xFFFFFFFF
            continue
        key = 0
        for k in range(3):
            ext = hi[k] - lo[k]
            x = (origins[r, k] + tn * directions[r, k] - lo[k]) / ext if ext > 0.0 else 0.0
            q = int(min(max(x, 0.0), 1.0) * 1023.0)
            key |= _spread3(q) << k
        keys[r] = key
    return keys


@allocating_scalar
def radix_argsort(keys):
    """Stable argsort of uint32 keys: LSD radix sort, 3 passes of 11 bits."""
    n = keys.shape[0]
    perm = np.arange(n).astype(np.int32)
    tmp = np.empty(n, np.int32)
    cnt = np.empty(2048, np.int64)
    for shift in (0, 11, 22):
        cnt[:] = 0
        for i in range(n):
            cnt[(keys[perm[i]] >> shift) & 2047] += 1
        total = 0
        for b in range(2048):
            c = cnt[b]
            cnt[b] = total
            total += c
        for i in range(n):
            p = perm[i]
            b = (keys[p] >> shift) & 2047
            tmp[cnt[b]] = p
            cnt[b] += 1
        perm, tmp = tmp, perm
    return perm


@kernel
def _gather_rays(perm, origins, directions, t_max):
    n = perm.shape[0]
    o = np.empty((n, 3))
    d = np.empty((n, 3))
    tm = np.empty(n)
    for i in numba.prange(n):
        p = perm[i]
        for k in range(3):
            o[i, k] = origins[p, k]
            d[i, k] = directions[p, k]
        tm[i] = t_max[p]
    return o, d, tm


@kernel
def _scatter_closest(perm, t, tri, nb, nt):
    n = perm.shape[0]
    t_out, tri_out, nb_out, nt_out = _closest_results(n)
    for i in numba.prange(n):
        p = perm[i]
        t_out[p] = t[i]
        tri_out[p] = tri[i]
        nb_out[p] = nb[i]
        nt_out[p] = nt[i]
    return t_out, tri_out, nb_out, nt_out


SORT_MIN_BYTES = 8 * 2 ** 20  # 8 MiB; rays at smaller meshes are traced as given (docs/bvh.md, "Ray reordering")


def _in_caches(node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id,
               min_bytes):
    """Do mesh `mesh_id`'s nodes and triangles take less than `min_bytes`? Its rays then
    find them in the caches whatever their order, and reordering them costs more than
    it saves."""
    nodes = node_offset[mesh_id + 1] - node_offset[mesh_id]
    slots = tri_offset[mesh_id + 1] - tri_offset[mesh_id]
    size = nodes * (node_bounds[0].nbytes + node_child[0].nbytes) + slots * (
        tri_verts[0].nbytes // LANES + tri_index.itemsize)
    return size < min_bytes


def _closest_in_order(order, origins, directions, t_max, *mesh):
    """`intersect_closest_incoherent` of the rays taken in `order` (copied into that order
    first, so the traversal reads them one after another), results in the caller's order."""
    o, d, tm = _gather_rays(order, origins, directions, t_max)
    return _scatter_closest(order, *intersect_closest_incoherent(o, d, tm, *mesh))


def intersect_closest_sorted(origins, directions, t_max, node_bounds, node_child, tri_verts,
                             tri_index, node_offset, tri_offset, mesh_id,
                             min_bytes=SORT_MIN_BYTES):
    """`intersect_closest_batch` for incoherent rays: sort the rays by where they enter
    the mesh's box (`ray_sort_keys`), trace in that order (`intersect_closest_incoherent`:
    no ray packets), return in the caller's order. A mesh whose nodes and triangles take
    less than `min_bytes` stays in the caches without the sort, which would cost more than
    it saves: its rays are traced as given."""
    mesh = (node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id)
    if _in_caches(*mesh, min_bytes):
        return intersect_closest_incoherent(origins, directions, t_max, *mesh)
    b = node_bounds[node_offset[mesh_id]].astype(np.float64)
    lo, hi = b[0:3].min(axis=1), b[3:6].max(axis=1)
    order = radix_argsort(ray_sort_keys(origins, directions, lo, hi))
    return _closest_in_order(order, origins, directions, t_max, *mesh)


def intersect_closest_image(origins, directions, t_max, node_bounds, node_child, tri_verts,
                            tri_index, node_offset, tri_offset, mesh_id, width,
                            min_bytes=SORT_MIN_BYTES):
    """`intersect_closest_batch` for the rays of a camera, pixel y·width + x in scanline
    order: at a mesh of `min_bytes` or more they are traced in `image_order` as streams
    (`intersect_closest_stream`), each an 8×8 square of pixels where both sides are
    multiples of 8 (a run cut by the image's edges elsewhere) whose rays share the nodes
    they visit, and the streams after it its neighbours, whose nodes are still in the
    caches. Rays that are not an image (n not a multiple of width) and trees not 4 wide
    are traced as given."""
    if int(width) != width or width < 1:
        raise ValueError(f"an image's width must be a whole number >= 1, got {width!r}")
    mesh = (node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset, mesh_id)
    n = origins.shape[0]
    width = int(width)
    if n % width or node_bounds.shape[2] != 4 or _in_caches(*mesh, min_bytes):
        return intersect_closest_batch(origins, directions, t_max, *mesh)
    return intersect_closest_stream(origins, directions, t_max, *mesh,
                                    image_order(width, n // width))
