"""CSG (rtpy/csg.py) along whole lines: membership against independent implicit tests,
the identities of NUMERICS.md §6 (exact, since both sides sweep the same crossings),
regularisation of flush and rotated copies, planes as sheets, and rays from inside."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from rtpy.compile.flatten import flatten
from rtpy.compile.world import build_world
from rtpy.csg import CSG_TAU, ENTERS, LEAVES, PART_SLOTS, SHEET, contains, csg_hit, primitive_hits
from rtpy.scene.camera import Camera
from rtpy.scene.job import RenderJob
from rtpy.scene.nodes import BOX, CONE, CSG, CYLINDER, PLANE, SPHERE, TORUS, Node
from rtpy.scene.transforms import rotation, scaling, translation
from rtpy.shading.surface import object_normal, spawn_point

from .render.test_intersect import ray_batch
from .render.test_pixels import render_text

INF = math.inf
SOLIDS = (SPHERE, BOX, CYLINDER, CONE, TORUS)


# ------------------------------------------------------------------ building trees
def leaf(kind, *ops, params=(0.0, 0.0, 0.0, 0.0), name="p"):
    """A geometry node; ops are 4x4 transforms in call order (2015 era: M = Tn···T1)."""
    return Node(name, ops=list(ops), primitive=kind, params=params)


def csg(op, a, b, *ops):
    return Node("csg", ops=list(ops), primitive=CSG, csg_op=op, operands=(a, b))


def world_of(*roots):
    """The World of CSG nodes (and primitives) side by side at the root."""
    root = Node("root", children=list(roots))
    job = RenderJob("out.png", 4, 4, Camera.look((0, 0, 5), (0, 0, -1), (0, 1, 0), 50),
                    (0, 0, 0), (), tuple(flatten(root, "2015")), "2015", "test", "test.lua")
    return build_world(job)


def crossings(world, tree, o, d):
    """Every surface crossing of the line o + t d with CSG tree `tree`, in order:
    [(t, instance, part, side)], side ENTERS, LEAVES or SHEET."""
    out, t_from = [], -INF
    for _ in range(400):
        t, prim, side, _ = csg_hit(*tree_args(world, tree), *o, *d, t_from, INF)
        if t == INF:
            return out
        out.append((t, prim // PART_SLOTS, prim % PART_SLOTS, side))
        t_from = t
    raise AssertionError("crossings do not end")


def tree_args(world, tree):
    """csg_hit's first arguments for tree number `tree` of the World."""
    return (world.inst_type, world.object_from_world, world.inst_params, world.csg_program,
            world.csg_start[tree], world.csg_start[tree + 1])


def tree_leaves(world, tree):
    program = world.csg_program[world.csg_start[tree]:world.csg_start[tree + 1]]
    return [int(c) for c in program if c >= 0]


# ------------------------------------------------------------------ the reference
def depth(kind, params, p):
    """How deep the object-space point p lies inside the canonical primitive: > 0 inside,
    < 0 outside, about its distance from the surface. Written from the implicit
    definitions (SPEC.md), not from rtpy's intersection code."""
    x, y, z = p
    rho = math.hypot(x, y)
    if kind == SPHERE:
        return 1.0 - math.sqrt(x * x + y * y + z * z)
    if kind == BOX:
        return min(x, 1 - x, y, 1 - y, z, 1 - z)
    if kind == CYLINDER:
        return min(z, 1 - z, params[0] + (params[1] - params[0]) * z - rho)
    if kind == CONE:
        return min(z, 1 - z, z - rho)
    if kind == TORUS:
        return params[0] - math.hypot(rho - 1.0, z)
    return -1.0  # a plane has no inside


def inside_tree(world, tree, p, margin=1e-9):
    """Membership by evaluating the tree of the World's program on the implicit tests;
    None when p is within `margin` of a primitive's surface (a line along a face)."""
    program = world.csg_program[world.csg_start[tree]:world.csg_start[tree + 1]]
    stack = []
    for code in program:
        if code >= 0:
            m = world.object_from_world[code]
            h = depth(world.inst_type[code], world.inst_params[code], m[:, :3] @ p + m[:, 3])
            if abs(h) < margin:
                return None
            stack.append(h > 0)
            continue
        b, a = stack.pop(), stack.pop()
        stack.append({-1: a or b, -2: a and b, -3: a and not b}[int(code)])
    return stack.pop()


# ------------------------------------------------------------------ strategies
coordinate = st.floats(-1.0, 1.0, allow_nan=False)
scale = st.floats(0.3, 1.6, allow_nan=False)
angle = st.floats(0.0, 360.0, allow_nan=False)


@st.composite
def primitives(draw, kinds=SOLIDS):
    kind = draw(st.sampled_from(kinds))
    params = (0.0, 0.0, 0.0, 0.0)
    if kind == CYLINDER:
        params = (draw(st.floats(0.0, 1.0)), 1.0, 0.0, 0.0)
        if draw(st.booleans()):
            params = (1.0, params[0], 0.0, 0.0)
    elif kind == TORUS:
        params = (draw(st.floats(0.1, 0.9)), 0.0, 0.0, 0.0)
    ops = [scaling(draw(scale), draw(scale), draw(scale)),
           rotation(draw(st.sampled_from("xyz")), draw(angle)),
           translation(draw(coordinate), draw(coordinate), draw(coordinate))]
    return leaf(kind, *ops, params=params)


def trees(kinds=SOLIDS):
    """CSG trees of 2 to about 6 primitives (a CSG node at the top)."""
    sub = st.recursive(primitives(kinds), lambda sub: st.builds(
        csg, st.sampled_from("uid"), sub, sub), max_leaves=3)
    return st.builds(csg, st.sampled_from("uid"), sub, sub)


@st.composite
def lines(draw):
    """A line from a point on the sphere of radius 6 through a point of [-1.5, 1.5]³,
    with an unnormalised direction."""
    u, v = draw(st.floats(-1.0, 1.0)), draw(st.floats(0.0, 2 * math.pi))
    o = 6.0 * np.array([math.sqrt(1 - u * u) * math.cos(v), math.sqrt(1 - u * u) * math.sin(v), u])
    target = np.array([draw(st.floats(-1.5, 1.5)) for _ in range(3)])
    return o, (target - o) * draw(st.floats(0.1, 3.0))


def sample_points(world, tree, o, d):
    """Parameters along the line halfway between consecutive primitive crossings, more
    than 1e-6 from both (beyond any clustering), and beyond the first and last."""
    ts = []
    for i in tree_leaves(world, tree):
        n, *hits = primitive_hits(world.inst_type[i], world.inst_params, world.object_from_world,
                                  i, *o, *d)
        ts += [t for t in hits[:n] if math.isfinite(t)]
    ts = sorted(ts)
    if not ts:
        return [0.0]
    samples = [ts[0] - 1.0, ts[-1] + 1.0]
    samples += [(a + b) / 2 for a, b in zip(ts, ts[1:]) if b - a > 2e-6]
    return samples


# ------------------------------------------------------------------ membership
@settings(max_examples=300, deadline=None)
@given(trees(), lines())
def test_crossings_alternate_and_bound_exactly_the_points_inside(tree, line):
    """Between consecutive crossings the line is inside the solid exactly when the
    implicit tests say so, and crossings alternate entering / leaving (NUMERICS.md §6:
    membership, well-formed lists)."""
    world = world_of(tree)
    o, d = line
    found = crossings(world, 0, o, d)
    solid = [c for c in found if c[3] != SHEET]  # (a tangent graze is a sheet)
    assert [c[3] for c in solid] == [ENTERS if k % 2 == 0 else LEAVES for k in range(len(solid))]
    assert all(a[0] < b[0] for a, b in zip(found, found[1:]))
    for t in sample_points(world, 0, o, d):
        state = sum(1 for c in solid if c[0] < t) % 2 == 1
        assert inside_tree(world, 0, o + t * d) in (state, None), (t, found)


@settings(max_examples=100, deadline=None)
@given(trees(), lines())
def test_each_crossing_lies_on_the_primitive_it_names(tree, line):
    """The reported primitive is one of the tree's and its own crossings include t."""
    world = world_of(tree)
    o, d = line
    for t, inst, part, _ in crossings(world, 0, o, d):
        assert inst in tree_leaves(world, 0)
        n, *hits = primitive_hits(world.inst_type[inst], world.inst_params,
                                  world.object_from_world, inst, *o, *d)
        assert t in hits[:n] and part in hits[4:4 + n]


# ------------------------------------------------------------------ identities
def copy(node):
    """The same solid in the same place: its crossings are the same numbers."""
    if node.primitive == CSG:
        return csg(node.csg_op, copy(node.operands[0]), copy(node.operands[1]), *node.ops)
    return leaf(node.primitive, *node.ops, params=node.params)


def alone(world, inst, o, d):
    """The crossings a primitive alone has as a solid: each span entered and left, or
    one sheet where it is shorter than τ (a tangent line's double root)."""
    n, *hits = primitive_hits(world.inst_type[inst], world.inst_params, world.object_from_world,
                              inst, *o, *d)
    out = []
    for k in range(0, n, 2):
        t0, t1 = hits[k], hits[k + 1]
        if t1 - t0 <= CSG_TAU * (np.abs(o).max() + abs(t1) * np.abs(d).max()):
            out.append((t0, SHEET))
        else:
            out += [(t0, ENTERS), (t1, LEAVES)]
    return out


@settings(max_examples=100, deadline=None)
@given(primitives(SOLIDS + (PLANE,)), primitives(SOLIDS + (PLANE,)), primitives(SOLIDS + (PLANE,)),
       lines())
def test_the_boolean_identities_hold_exactly(a, b, c, line):
    """NUMERICS.md §6's identities. Both sides sweep the same crossings (copies in the
    same place give the same numbers), so the lists must be equal, not only close."""
    C = copy
    o, d = line
    pairs = [
        (csg("u", a, b), csg("u", C(b), C(a))),                      # commutativity
        (csg("i", a, b), csg("i", C(b), C(a))),
        (csg("u", csg("u", a, b), c), csg("u", C(a), csg("u", C(b), C(c)))),  # associativity
        (csg("i", csg("i", a, b), c), csg("i", C(a), csg("i", C(b), C(c)))),
        (csg("i", a, csg("u", b, c)), csg("u", csg("i", C(a), C(b)), csg("i", C(a), C(c)))),
        (csg("d", a, csg("u", b, c)), csg("d", csg("d", C(a), C(b)), C(c))),
        (csg("d", a, csg("i", b, c)), csg("u", csg("d", C(a), C(b)), csg("d", C(a), C(c)))),
        (csg("u", a, csg("i", C(a), b)), C(a)),                      # absorption
        (csg("u", a, C(a)), C(a)),                                   # idempotence
        (csg("i", a, C(a)), C(a)),
    ]
    for left, right in pairs:
        world = world_of(left, right)
        got = [(t, side) for t, _, _, side in crossings(world, 0, o, d)]
        if right.primitive == CSG:
            assert got == [(t, side) for t, _, _, side in crossings(world, 1, o, d)]
        else:  # the bare primitive is the scene's second instance
            assert got == alone(world, 1, o, d)


@settings(max_examples=100, deadline=None)
@given(primitives(), primitives(), lines())
def test_a_minus_b_lies_within_a_and_outside_b(a, b, line):
    """A − B ⊆ A: the middle of every span of the difference is inside A and outside B,
    by the implicit tests of each operand alone."""
    world = world_of(csg("d", a, b))
    o, d = line
    found = [c for c in crossings(world, 0, o, d) if c[3] != SHEET]
    leaf_a, leaf_b = tree_leaves(world, 0)
    for (t0, *_), (t1, *_) in zip(found[::2], found[1::2]):
        p = o + 0.5 * (t0 + t1) * d
        ma, mb = world.object_from_world[leaf_a], world.object_from_world[leaf_b]
        in_a = depth(a.primitive, a.params, ma[:, :3] @ p + ma[:, 3])
        in_b = depth(b.primitive, b.params, mb[:, :3] @ p + mb[:, 3])
        assert in_a > -1e-9 and in_b < 1e-9, (t0, t1)


@settings(max_examples=150, deadline=None)
@given(trees(), lines())
def test_each_crossing_enters_against_the_normal_the_renderer_uses(tree, line):
    """ENTERS where d · n < 0 and LEAVES where d · n > 0, n the world normal that
    surface_frames makes (object_normal through normal_from_object, which is negated
    for a primitive the solid sees from inside), at crossings that are not grazes."""
    world = world_of(tree)
    o, d = line
    mt = world.meshes
    for t, inst, part, side in crossings(world, 0, o, d):
        if side == SHEET:
            continue
        p = o + t * d
        g = object_normal(world.inst_type[inst], world.object_from_world, inst, part, 0.0, 0.0,
                          mt.vertices, mt.triangles, mt.tri_offset, -1, mt.corner_normals, False,
                          *p, world.inst_params)[:3]
        n = world.normal_from_object[inst] @ np.array(g)
        cosine = (n @ d) / (np.linalg.norm(n) * np.linalg.norm(d))
        if abs(cosine) > 1e-6:
            assert (cosine < 0) == (side == ENTERS), (t, inst, part, side, cosine)


# ------------------------------------------------------------------ regularisation
def moved_copy(node, how, *after):
    """The same primitive, placed by a matrix that rounds differently: turned a full
    circle, or translated by v and back (then the transforms `after`)."""
    if how == "turned":
        extra = [rotation("x", 360.0), rotation("y", 360.0)]
    else:
        extra = [translation(0.3, -0.7, 0.1), translation(-0.3, 0.7, -0.1)]
    return leaf(node.primitive, *node.ops, *extra, *after, params=node.params)


@settings(max_examples=150, deadline=None)
@given(primitives(kinds=(SPHERE, BOX, CYLINDER, CONE)), st.sampled_from(["turned", "moved"]),
       lines(), st.sampled_from([0.0, 1e3, 1e5]))
def test_a_solid_minus_its_rounded_copy_is_empty(a, how, line, far):
    """A − A' = ∅, A ∪ A' = A, A ∩ A' = A for a copy A' whose crossings differ from A's by
    rounding (NUMERICS.md §6: "make A − A a real test"), near the origin and, with the
    line, moved `far` along x (where rounding grows with the coordinates, which τ
    follows). Without the clusters of CSG_TAU the difference leaves slivers and the
    others have crossings a few ulps apart. (Not the torus: at a grazing angle its
    roots differ by more than τ, √u, and a sliver of the difference is then real in
    floating point; NUMERICS.md §3 allows hits beyond 10× the offset there.) Lines
    that only touch A or A' (tangent, through the cone's apex) or lie in a face (a
    box's edge) are left out: such a point is in one and, rounded the other way, not
    in the other, a difference no τ along the line can see."""
    o, d = line
    shift = translation(far, 0.0, 0.0)
    o = o + np.array([far, 0.0, 0.0])
    first, second = leaf(a.primitive, *a.ops, shift, params=a.params), moved_copy(a, how, shift)
    world = world_of(csg("d", first, second), csg("u", copy(first), moved_copy(a, how, shift)),
                     csg("i", copy(first), moved_copy(a, how, shift)), copy(first),
                     moved_copy(a, how, shift))
    bare = len(world.csg_start) - 1  # the bare copies come after the three trees
    reference = alone(world, bare, o, d)
    for inst in (bare, bare + 1):
        spans = alone(world, inst, o, d)
        assume(all(side != SHEET for _, side in spans))  # a tangent line, the cone's apex
        m = world.object_from_world[inst]
        for (t0, side), (t1, _) in zip(spans, spans[1:]):
            p = o + 0.5 * (t0 + t1) * d
            if side == ENTERS:  # not a line in a face (a box's edge)
                assume(depth(a.primitive, a.params, m[:, :3] @ p + m[:, 3]) > 1e-9 * (1 + far))
    assert crossings(world, 0, o, d) == []
    for tree in (1, 2):
        got = crossings(world, tree, o, d)
        assert [side for *_, side in got] == [side for _, side in reference]
        for (t, *_), (t_ref, _) in zip(got, reference):
            assert abs(t - t_ref) <= 1e-12 * (np.abs(o).max() + abs(t_ref) * np.abs(d).max())


def test_touching_solids_meet_in_no_face():
    """Two cubes side by side: their union has no face where they touch, their
    intersection is empty (a regularised boolean has no zero-thickness parts), and
    so is that of two balls touching at a point, seen through it."""
    a, b = leaf(BOX, name="a"), leaf(BOX, translation(1.0, 0.0, 0.0), name="b")
    p, q = leaf(SPHERE, name="p"), leaf(SPHERE, translation(2.0, 0.0, 0.0), name="q")
    world = world_of(csg("i", a, b), csg("i", p, q), csg("u", copy(a), copy(b)))
    x = np.array([1.0, 0.0, 0.0])
    assert crossings(world, 0, np.array([-1.0, 0.3, 0.6]), x) == []
    assert crossings(world, 1, np.array([-3.0, 0.0, 0.0]), x) == []
    assert [c[::3] for c in crossings(world, 2, np.array([-1.0, 0.3, 0.6]), x)] == [
        (1.0, ENTERS), (3.0, LEAVES)]


def test_flush_faces_leave_no_sliver_and_no_inner_face():
    """Two unit cubes side by side: their union has no face at x = 1 where they touch,
    and a cutter flush with a face removes a slab without a skin."""
    left = leaf(BOX, name="left")
    right = leaf(BOX, translation(1.0, 0.0, 0.0), name="right")
    slab = leaf(BOX, scaling(0.5, 1.0, 1.0), translation(0.5, 0.0, 0.0), name="cutter")
    world = world_of(csg("u", left, right), csg("d", copy(left), slab))
    o, d = np.array([-1.0, 0.3, 0.6]), np.array([1.0, 0.0, 0.0])
    assert [(t, side) for t, _, _, side in crossings(world, 0, o, d)] == [(1.0, ENTERS), (3.0, LEAVES)]
    # the cutter ends where the cube does (x = 1): only x = 0 .. 0.5 is left
    assert [(t, side) for t, _, _, side in crossings(world, 1, o, d)] == [(1.0, ENTERS), (1.5, LEAVES)]


def test_a_cluster_reports_the_surface_of_its_last_change():
    """A ball grazing a ray exactly where the ray enters a box, in their union: in the
    cluster at t = 3 the state goes in (ball), out (ball, a double root), in (box); the
    hit is the box's face, not the ball's grazing point (whose normal is at right
    angles to the ray)."""
    ball = leaf(SPHERE, translation(0.0, 1.5, 0.5), name="ball")
    box = leaf(BOX, name="box")
    world = world_of(csg("u", ball, box))
    (t, inst, part, side), *_ = crossings(world, 0, np.array([-3.0, 0.5, 0.5]),
                                          np.array([1.0, 0.0, 0.0]))
    assert (t, world.names[inst], part, side) == (3.0, "box", 0, ENTERS)


# ------------------------------------------------------------------ planes and sheets
def test_a_plane_is_a_sheet_where_the_solid_closure_meets_it():
    """A plane (zero thickness) in a union shows where it is outside the other solid, in
    an intersection it is the disc inside it, subtracted it removes nothing, and minus
    a solid it has a hole there."""
    sphere = leaf(SPHERE, scaling(0.5, 0.5, 0.5), name="ball")
    plane = leaf(PLANE, scaling(2.0, 1.0, 2.0), name="sheet")
    world = world_of(csg("u", sphere, plane), csg("i", copy(sphere), copy(plane)),
                     csg("d", copy(sphere), copy(plane)), csg("d", copy(plane), copy(sphere)))
    down = np.array([0.0, -1.0, 0.0])
    centre, rim = np.array([0.0, 5.0, 0.0]), np.array([1.5, 5.0, 0.0])
    sides = {k: [(t, side) for t, _, _, side in crossings(world, k, centre, down)] for k in range(4)}
    assert sides[0] == [(4.5, ENTERS), (5.5, LEAVES)]     # the plane inside the ball: no face
    assert sides[1] == [(5.0, SHEET)]                      # the disc
    assert sides[2] == sides[0]                            # nothing cut
    assert sides[3] == []                                  # the hole
    assert crossings(world, 0, rim, down)[0][::3] == (5.0, SHEET)
    assert crossings(world, 1, rim, down) == []
    assert crossings(world, 2, rim, down) == []             # outside the ball: nothing
    assert crossings(world, 3, rim, down)[0][::3] == (5.0, SHEET)


def test_sheets_follow_regularised_booleans_through_the_tree():
    """A plane subtracted from b cuts nothing, so A − (B − P) is A − B (no lid inside
    the bite); a floor plane with a box resting on it keeps the square under the box
    in P − B, seen from above and below, and P ∩ B is empty there, so (P ∩ B) ∪ (P − B)
    is the floor."""
    A = leaf(BOX, translation(-0.5, -0.5, -0.5), scaling(2.0, 2.0, 2.0), name="block")
    B = leaf(SPHERE, scaling(0.6, 0.6, 0.6), translation(0.0, 1.0, 0.0), name="ball")
    P = leaf(PLANE, translation(0.0, 0.8, 0.0), name="cut")
    world = world_of(csg("d", A, B), csg("d", copy(A), csg("d", copy(B), P)))
    o, d = np.array([0.1, 5.0, 0.1]), np.array([0.0, -1.0, 0.0])
    assert [c[::3] for c in crossings(world, 1, o, d)] == [c[::3] for c in crossings(world, 0, o, d)]
    floor = leaf(PLANE, scaling(3.0, 1.0, 3.0), name="floor")
    cube = leaf(BOX, name="cube")
    world = world_of(csg("d", floor, cube), csg("i", copy(floor), copy(cube)),
                     csg("u", csg("i", copy(floor), copy(cube)), csg("d", copy(floor), copy(cube))))
    for o, d in ((np.array([0.4, 5.0, 0.3]), np.array([0.0, -1.0, 0.0])),
                 (np.array([0.4, -5.0, 0.3]), np.array([0.0, 1.0, 0.0]))):
        assert [c[::3] for c in crossings(world, 0, o, d)] == [(5.0, SHEET)]
        assert crossings(world, 1, o, d) == []
        assert [c[::3] for c in crossings(world, 2, o, d)] == [(5.0, SHEET)]


@settings(max_examples=150, deadline=None)
@given(primitives(kinds=(SPHERE, BOX, CYLINDER, CONE)), primitives(kinds=(SPHERE, BOX, CYLINDER, CONE)),
       lines())
def test_a_convex_result_is_crossed_at_most_twice(a, b, line):
    """The intersection of two convex solids is convex: a line enters it at most once
    (NUMERICS.md §6, metamorphic properties)."""
    world = world_of(csg("i", a, b))
    o, d = line
    assert len([c for c in crossings(world, 0, o, d) if c[3] != SHEET]) in (0, 2)


# ------------------------------------------------------------------ rays from inside
@settings(max_examples=100, deadline=None)
@given(trees(), lines(), st.floats(0.05, 0.95))
def test_a_ray_starting_anywhere_sees_the_crossings_ahead_of_it(tree, line, share):
    """From any origin on the line (inside the solid or not) the first hit in (0, inf) is
    the first crossing of the whole line beyond it, going the same way (NUMERICS.md
    §6.3), and the implicit test agrees that the origin is inside exactly when an odd
    number of crossings lie behind it."""
    world = world_of(tree)
    o, d = line
    found = crossings(world, 0, o, d)
    if not found:
        return
    t_origin = found[0][0] + share * (found[-1][0] - found[0][0] + 1.0)
    start = o + t_origin * d
    ahead = [c for c in found if c[0] > t_origin * (1 + 1e-9) + 1e-9]
    t, prim, side, _ = csg_hit(*tree_args(world, 0), *start, *d, 0.0, INF)
    if ahead:
        assert t == pytest.approx(ahead[0][0] - t_origin, rel=1e-6, abs=1e-6)
        assert side == ahead[0][3]
    else:
        assert t == INF
    before = sum(1 for c in found if c[0] < t_origin and c[3] != SHEET) % 2 == 1
    if not any(abs(c[0] - t_origin) < 1e-6 for c in found):
        assert inside_tree(world, 0, start) in (before, None)


@settings(max_examples=100, deadline=None)
@given(trees(), lines(), st.integers(0, 2 ** 32 - 1))
def test_rays_spawned_on_a_solid_do_not_meet_it_again_at_once(tree, line, seed):
    """From every crossing, rays leave as the renderer spawns them (shading/surface.py:
    `spawn_point`, the hit re-projected onto its primitive and at least CSG_SPAWN of its
    size off it along the normal, to the side they go): reflected
    ones away from the solid, transmitted ones into it or out of it. None meets the
    solid again within 10× the offset (NUMERICS.md §3: the bound for CSG). Points on
    an edge of the solid, where another primitive's surface passes within 1e-6, and
    lines along a face are left out: a ray leaving there may rightly meet the other
    face at once."""
    world = world_of(tree)
    o, d = line
    rng = np.random.default_rng(seed)
    mt = world.meshes
    for t, inst, part, side in crossings(world, 0, o, d):
        if side == SHEET:  # a graze, or a cone's apex: the surface is right there
            continue
        p = o + t * d
        step = 1e-3 * d / np.linalg.norm(d)
        near = [(k, q) for k in tree_leaves(world, 0) for q in (p, p - step, p + step)
                if k != inst or q is not p]
        if any(abs(depth(world.inst_type[k], world.inst_params[k],
                         world.object_from_world[k][:, :3] @ q + world.object_from_world[k][:, 3]))
               < 1e-6 for k, q in near):
            continue  # on an edge of the solid, or a line along a face
        g = object_normal(world.inst_type[inst], world.object_from_world, inst, part, 0.0, 0.0,
                          mt.vertices, mt.triangles, mt.tri_offset, -1, mt.corner_normals, False,
                          *p, world.inst_params)[:3]
        n = world.normal_from_object[inst] @ np.array(g)
        n = n / np.linalg.norm(n)
        if n @ d > 0:
            n = -n  # the side the ray came from
        p = np.array(spawn_point(world.inst_type[inst], part, world.object_from_world,
                                 world.world_from_object, world.inst_params, inst, *p,
                                 0.0, 0.0, mt.vertices, mt.triangles, 0, *n, True,
                                 np.abs(o).max() + abs(t) * np.abs(d).max()))
        p, offset = p[:3], p[3]
        for sign in (1.0, -1.0):  # back the way it came (reflected), on through (transmitted)
            w = rng.normal(size=3)
            w = w - (w @ n) * n + sign * (0.05 + rng.random()) * n
            w /= np.linalg.norm(w)
            start = p + sign * offset * n
            hit, *_ = csg_hit(*tree_args(world, 0), *start, *w, 0.0, INF)
            assert hit > 10 * offset, (t, side, sign, hit, offset)


@settings(max_examples=100, deadline=None)
@given(trees(), lines(), st.sampled_from(["moved", "scaled", "started later"]),
       st.sampled_from([1e-3, 0.5, 7.0, 1e4]))
def test_crossings_follow_the_scene_and_the_ray(tree, line, how, k):
    """Metamorphic (NUMERICS.md §6): moving scene and ray by v leaves t alone (to within
    the rounding of coordinates of size |v|), scaling both by k (the direction too)
    leaves t alone, and starting the ray k further along subtracts k from every t."""
    o, d = line
    world = world_of(tree)
    base = crossings(world, 0, o, d)
    assume(all(side != SHEET for *_, side in base))
    # not a line along a face (a box's edge), where moving it decides in or out
    along = np.linspace(0.0, 2.0 * np.linalg.norm(o) / np.linalg.norm(d), 600)
    assume(all(inside_tree(world, 0, o + t * d, 1e-7) is not None
               for t in list(along) + sample_points(world, 0, o, d)))
    assume(all(b[0] - a[0] > 1e-6 for a, b in zip(base, base[1:])))
    if how == "moved":
        v = np.array([k, -0.5 * k, 0.25 * k])
        tree.ops.append(translation(*v))
        o2, d2, shift, tol = o + v, d, 0.0, 1e-9 * (1 + k)
    elif how == "scaled":
        tree.ops.append(scaling(k, k, k))
        o2, d2, shift, tol = k * o, k * d, 0.0, 1e-9
    else:
        o2, d2, shift, tol = o + k * d, d, k, 1e-9 * (1 + k)
    moved = crossings(world_of(tree), 0, o2, d2)
    assert [c[3] for c in moved] == [c[3] for c in base]  # (which of two flush faces: either)
    for (t, *_), (t_base, *_) in zip(moved, base):
        assert abs(t - (t_base - shift)) <= tol * (1 + abs(t_base))


def test_contains_evaluates_the_postfix_tree():
    """a b u c d: (a ∪ b) − c, primitives numbered 0, 1, 2 in program order."""
    program = np.array([5, 6, -1, 7, -3], np.int32)
    for mask in range(8):
        a, b, c = mask & 1, (mask >> 1) & 1, (mask >> 2) & 1
        assert contains(program, 0, 5, mask) == int((a or b) and not c)


# ------------------------------------------------------------------ in the renderer
BITE = """
red = gr.material({0.9, 0.1, 0.1}, {0.3, 0.3, 0.3}, 20)
blue = gr.material({0.1, 0.1, 0.9}, {0.3, 0.3, 0.3}, 20)
root = gr.node('root')
ball = gr.sphere('ball')
ball:set_material(red)
cutter = gr.cube('cutter')
cutter:set_material(blue)
root:add_child(gr.csg('bitten', 'd', ball, cutter))
"""


def world_from_lua(tmp_path, text, camera="{0, 0, 6}, {0, 0, -1}, {0, 1, 0}, 50"):
    from rtpy.lua.runtime import load_scene
    scene = tmp_path / "scene.lua"
    scene.write_text(text + f"gr.render(root, 'out.png', 8, 8, {camera}, {{0.1, 0.1, 0.1}}, {{}})\n")
    return build_world(load_scene(scene, echo=lambda *a: None)[0])


def frames_of(world, origin, direction, use_bounds=True):
    from rtpy.render.intersect import intersect_closest
    from rtpy.shading.surface import surface_frames
    rays = ray_batch(np.array(origin, float), np.array(direction, float), np.full(len(origin), INF))
    hits, _, prim_tests = intersect_closest(rays, world.geometry, use_bounds)
    return hits, surface_frames(rays, hits, world, False), prim_tests


@pytest.mark.parametrize("use_bounds", [True, False])
def test_a_face_cut_by_a_difference_is_entered_and_shows_a_material(tmp_path, use_bounds):
    """A ray into the bite meets the cube's face x = 0 at t = 3: the solid is entered
    there (the cube's normal turned over, NUMERICS.md §6.5), and the face is red, the
    ball's (the manual's rule). A ray beside the bite meets the ball itself."""
    world = world_from_lua(tmp_path, BITE)
    hits, frames, prim_tests = frames_of(world, [[3.0, 0.3, 0.3], [3.0, -0.3, 0.3]],
                                         [[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], use_bounds)
    assert hits.t[0] == 3.0 and hits.t[1] == pytest.approx(3.0 - math.sqrt(1 - 0.18))
    assert list(frames.entering) == [True, True]
    assert np.allclose(frames.ng[0], [1.0, 0.0, 0.0])
    assert [tuple(world.mat_kd[m]) for m in frames.material] == [(0.9, 0.1, 0.1)] * 2
    assert prim_tests == 4  # both primitives, for each ray


def test_a_ray_from_inside_a_solid_leaves_it(tmp_path):
    """The camera in a lens (two balls' intersection): the first hit is where it leaves,
    with the normal facing the ray."""
    lens = ("root = gr.node('root')\na = gr.sphere('a')\na:translate(0, 0, -0.6)\n"
            "b = gr.sphere('b')\nb:translate(0, 0, 0.6)\nroot:add_child(gr.csg('lens', 'i', a, b))\n")
    world = world_from_lua(tmp_path, lens)
    hits, frames, _ = frames_of(world, [[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]], [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    assert hits.t[0] == pytest.approx(0.4) and hits.t[1] == pytest.approx(2.6)
    assert list(frames.entering) == [False, True]
    assert np.allclose(frames.ng, [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])


GLASS = """
glass = gr.rr_material({{0.1, 0.1, 0.1}}, {{0.8, 0.8, 0.8}}, 50, 0.1, 0.9, 1.5)
floor = gr.material({{0.7, 0.6, 0.3}}, {{0, 0, 0}}, 0)
root = gr.node('root')
f = gr.cube('floor')
f:set_material(floor)
f:scale(8, 0.2, 8)
f:translate(-4, -1.4, -4)
root:add_child(f)
{solid}
gr.render(root, 'out.png', 24, 24, {{0.3, 1.2, 4}}, {{-0.1, -0.4, -1}}, {{0, 1, 0}}, 50,
          {{0.2, 0.2, 0.2}}, {{gr.light({{2, 4, 3}}, {{0.9, 0.9, 0.9}}, {{1, 0, 0}})}})
"""
BALL = "g = gr.sphere('g')\ng:set_material(glass)\nroot:add_child(g)\n"
BALL_AS_CSG = ("g = gr.sphere('g')\nh = gr.sphere('h')\nh:rotate('z', 360)\n"
               "c = gr.csg('c', 'i', g, h)\nc:set_material(glass)\nroot:add_child(c)\n")


def test_a_solid_equal_to_a_primitive_renders_as_the_primitive(tmp_path):
    """A glass ball and its intersection with a copy turned a full circle (whose
    crossings differ by rounding) give the same picture, reflected and refracted rays
    (which start on or inside the solid) and shadow rays included; and -n gives it
    too."""
    plain, _ = render_text(tmp_path, GLASS.format(solid=BALL), depth=4)
    solid, stats = render_text(tmp_path, GLASS.format(solid=BALL_AS_CSG), depth=4)
    brute, _ = render_text(tmp_path, GLASS.format(solid=BALL_AS_CSG), depth=4, use_bounds=False)
    assert stats.refracted_rays > 0 and stats.csg_solids == 1
    assert np.abs(plain - solid).max() < 1e-6 and np.array_equal(solid, brute)
    assert "CSG solids:                  1 (their operands' crossings swept in " \
           "intersect_closest and cast_shadow_rays)" in stats.report()
    _, no_csg = render_text(tmp_path, GLASS.format(solid=BALL), depth=4)
    assert "CSG" not in no_csg.report()


RING = """
plain = gr.material({{0.8, 0.8, 0.8}}, {{0, 0, 0}}, 0)
root = gr.node('root')
f = gr.cube('floor')
f:set_material(plain)
f:scale(6, 0.1, 6)
f:translate(-3, -2.1, -3)
root:add_child(f)
{solid}
gr.render(root, 'out.png', 33, 33, {{0, 6, 0.01}}, {{0, -1, 0}}, {{0, 0, -1}}, 50,
          {{0.1, 0.1, 0.1}}, {{gr.light({{20, 20, 0}}, {{1, 1, 1}}, {{1, 0, 0}})}})
"""
HOLED = ("b = gr.cube('b')\nb:translate(-0.5, -0.5, -0.5)\nb:scale(2, 0.4, 2)\n"
         "h = gr.cylinder('h', 0.4, 0.4, 4)\nh:translate(0, 0, -2)\nh:rotate('x', 90)\n"
         "s = gr.csg('s', 'd', b, h)\ns:set_material(plain)\nroot:add_child(s)\n")


def test_light_passes_through_a_hole_cut_by_a_difference(tmp_path):
    """A slab with a round hole, lit at 45° from the side, seen from straight above: its
    shadow falls on the floor beside it (ambient only there), with a lit spot where the
    light comes through the hole, as bright as the lit floor (kd (n·l) + ambient kd,
    n·l = cos 45°). Shadow rays cross the solid's bounds and must not be blocked by
    the part the difference removed."""
    image, stats = render_text(tmp_path, RING.format(solid=HOLED))
    assert stats.csg_solids == 1
    lit = 0.8 * math.cos(math.radians(45)) + 0.1 * 0.8
    assert image[16, 7] == pytest.approx([lit] * 3, abs=0.02)        # the spot, x = -2
    assert image[16, 4] == pytest.approx([0.08] * 3, abs=1e-9)       # the shadow around it
    assert image[14:19, 3:10].max() == pytest.approx(lit, abs=0.02)


@settings(max_examples=25, deadline=None)
@given(st.lists(trees(), min_size=3, max_size=3), st.integers(0, 2 ** 32 - 1))
def test_the_top_level_tree_packets_and_brute_force_find_each_solids_first_crossing(solids, seed):
    """Three CSG solids side by side, with the rays of a camera (neighbours, which go
    through the packets of four) and random ones: the BVH walk, -n and each tree's own
    csg_hit agree on t, the solid and the primitive hit (a solid's bounds must hold all
    of it, each solid must sweep its own tree)."""
    for k, tree in enumerate(solids):
        tree.ops.append(translation(3.0 * k - 3.0, 0, 0))
    world = world_of(*solids)
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[-1:1:12j, -1:1:12j]
    camera = np.stack([xs.ravel() * 0.6, ys.ravel() * 0.4, -np.ones(xs.size)], axis=1)
    origin = np.vstack([np.tile([0.0, 0.0, 8.0], (len(camera), 1)), rng.uniform(-8, 8, (200, 3))])
    direction = np.vstack([camera, rng.uniform(-3, 3, (200, 3)) - origin[len(camera):]])
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    n = len(origin)
    from rtpy.render.intersect import intersect_closest
    rays = ray_batch(origin, direction, np.full(n, INF))
    walk, _, _ = intersect_closest(rays, world.geometry, True)
    brute, _, _ = intersect_closest(rays, world.geometry, False)
    assert np.array_equal(walk.t, brute.t) and np.array_equal(walk.inst, brute.inst)
    assert np.array_equal(walk.prim, brute.prim)
    for r in range(n):
        best = (INF, -1, -1)
        for k in range(3):
            t, prim, _, _ = csg_hit(*tree_args(world, k), *origin[r], *direction[r],
                                    0.0, INF)
            if t < best[0]:
                best = (t, k, prim)
        assert (walk.t[r], walk.inst[r] if walk.inst[r] >= 0 else -1) == best[:2]
        if best[1] >= 0:
            assert walk.prim[r] == best[2]
