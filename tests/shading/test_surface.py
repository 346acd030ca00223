"""Surface frames (shading/surface.py): hit points re-projected onto the surface, and
spawned rays that neither hit the surface they leave nor skip thin geometry beside it
(NUMERICS.md §3)."""
import math

import mpmath
import numpy as np
import pytest

from rtpy.compile.world import build_world
from rtpy.csg import CSG_TAU
from rtpy.lua.runtime import load_scene
from rtpy.render.intersect import intersect_closest
from rtpy.render.records import RayBatch, nothing_left
from rtpy.shading.secondary import spawn_reflected_rays, spawn_refracted_rays
from rtpy.scene.nodes import TORUS
from rtpy.shading.surface import keep_reflection_above, reproject, surface_frames
from rtpy.shading.textures import apply_textures
from tests.render.test_intersect import ray_batch
from tests.spawning import meets_only_real_crossings
from tests.shapes.test_torus import mp_roots

# two shells of one primitive, the inner one g smaller about its middle; glass of index 1,
# so a ray that enters the outer one goes on straight and must meet the inner one next
SHELLS = {
    "sphere": ("gr.sphere('{name}')", (0.0, 0.0, 0.0)),
    "box": ("gr.cube('{name}')", (0.5, 0.5, 0.5)),
    "cylinder": ("gr.cylinder('{name}', 1, 1, 1)", (0.0, 0.0, 0.5)),
    "cone": ("gr.cone('{name}')", (0.0, 0.0, 0.5)),
    "plane": ("gr.plane('{name}')", (0.0, 0.0, 0.0)),
    "torus": ("gr.torus('{name}', 0.4, 1)", (1.0, 0.0, 0.0)),  # (rays meet its tube's top)
    # the unit ball less a corner: rays meet its ball, as the CSG solid's face
    "csg": ("gr.csg('{name}', 'i', gr.sphere('{name}a'), gr.nh_box('{name}b', {{-0.9, -0.9, -2}}, 4))",
            (0.0, 0.0, 0.0)),
    "mesh": ("gr.mesh('{name}', {{{{-1, -1, 0}}, {{1, -1, 0}}, {{1, 1, 0}}, {{-1, 1, 0}}}}, "
             "{{{{0, 1, 2, 3}}}})", (0.0, 0.0, 0.0)),
}


def shells_scene(tmp_path, kind, gap, at):
    """The outer shell, then the inner one (1 − gap smaller; a plane or mesh moved gap
    down instead), turned so that rays along −z meet a curved or flat face, at `at`."""
    make, middle = SHELLS[kind]
    lines = ["glass = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0, 1, 1)", "root = gr.node('root')"]
    for name, shrink in (("outer", 0.0), ("inner", gap)):
        lines.append(f"{name} = " + make.format(name=name))
        lines.append(f"{name}:translate({-middle[0]}, {-middle[1]}, {-middle[2]})")
        if kind in ("plane", "mesh"):
            lines.append(f"{name}:translate(0, {-shrink if kind == 'plane' else 0}, {-shrink if kind == 'mesh' else 0})")
        else:
            lines.append(f"{name}:scale({1 - shrink}, {1 - shrink}, {1 - shrink})")
        if kind in ("plane", "cylinder", "cone"):  # (the rays meet a plane's face, a wall)
            lines.append(f"{name}:rotate('x', 90)")
        lines.append(f"{name}:rotate('y', 17)")
        lines.append(f"{name}:translate({at}, {at / 3}, {-at / 2})")
        lines += [f"{name}:set_material(glass)", f"root:add_child({name})"]
    lines.append("gr.render(root, 'out.png', 1, 1, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 40, {0, 0, 0}, {})")
    (tmp_path / "shells.lua").write_text("\n".join(lines))
    # (a gr.mesh of Lua tables would make it a 2005 scene, whose transforms compose the other way)
    return load_scene(tmp_path / "shells.lua", era="2015", echo=lambda *a: None)[0]


def rays_at(at, n, rng, spread=0.5):
    origin = np.zeros((n, 3))
    origin[:, 0] = at + rng.uniform(-spread, spread, n)
    origin[:, 1] = at / 3 + rng.uniform(-spread, spread, n)
    origin[:, 2] = -at / 2 + 10.0
    direction = np.tile([0.0, 0.0, -1.0], (n, 1))
    direction[:, :2] += rng.uniform(-0.05, 0.05, (n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return ray_batch(origin, direction, np.full(n, np.inf))


@pytest.mark.parametrize("kind", list(SHELLS))
@pytest.mark.parametrize("at", [0.0, 1e3, 1e6])
def test_a_ray_through_a_shell_meets_the_next_one_a_hair_inside(tmp_path, kind, at):
    """Gaps of 1e-12 of the scene's size (its distance from the origin, at least 1): the
    transmitted ray starts between the two shells and its next hit is the inner one.
    (A spawn offset of 1e-9 of the size would start it beyond the inner shell.) A CSG
    solid's gap is 1e-9: csg_hit takes crossings within CSG_TAU = 1e-12 of the ray's
    reach (here about 20 and more) for one point (regularised booleans), so its spawned
    rays start beyond them."""
    gap = (1e-9 if kind == "csg" else 1e-12) * max(1.0, at)
    world = build_world(shells_scene(tmp_path, kind, gap, at))
    rays = rays_at(at, 400, np.random.default_rng(1), spread=0.2 if kind == "torus" else 0.3)
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    entered = np.flatnonzero(hits.inst == 0)
    assert entered.size > 100
    frames = surface_frames(rays, hits, world, False)
    refracted, _ = spawn_refracted_rays(rays, frames, world)
    assert refracted.size == entered.size
    after, _, _ = intersect_closest(refracted, world.geometry, True)
    assert (after.inst == 1).all(), np.unique(after.inst, return_counts=True)
    assert (after.t < 0.1).all(), after.t.max()  # its near side (not its far side, 1
    # or more away: the origin was not pushed past it into the inner solid)


from hypothesis import assume, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

CONVEX = {"sphere": "gr.sphere('s')", "box": "gr.cube('s')",
          "cylinder": "gr.cylinder('s', 1, 0.6, 2)", "cone": "gr.cone('s')"}


def one_solid(tmp_path, make, scale, angles, at, material="1, 0, 1"):
    """One solid (the Lua that makes it), turned, scaled, moved to `at`: a mirror, or the
    material's reflective, refractive and ior as given."""
    text = f"""m = gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, {material})
root = gr.node('root')
s = {make}
s:scale({scale[0]}, {scale[1]}, {scale[2]})
s:rotate('x', {angles[0]})
s:rotate('y', {angles[1]})
s:rotate('z', {angles[2]})
s:translate({at[0]}, {at[1]}, {at[2]})
s:set_material(m)
root:add_child(s)
gr.render(root, 'out.png', 1, 1, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 40, {{0, 0, 0}}, {{}})
"""
    (tmp_path / "solid.lua").write_text(text)
    return build_world(load_scene(tmp_path / "solid.lua", echo=lambda *a: None)[0])


def aimed_rays(world, rng, log_cos, n=64):
    """n rays at instance 0 from 3 sizes away, aimed at random points around its centre,
    some near its silhouette (grazing hits: 1 - 10^log_cos of the half size out at
    most); ray k's path id is k."""
    centre = 0.5 * (world.inst_lo[0] + world.inst_hi[0])
    size = float(np.max(world.inst_hi[0] - world.inst_lo[0]))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    side = np.cross(d, rng.normal(size=3))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    reach = size * (0.5 - 0.5 * 10.0 ** log_cos) * rng.uniform(0, 1, (n, 1))
    origin = centre + reach * side - 3 * size * d
    return RayBatch(origin, d, np.full(n, np.inf), np.zeros(n, np.int64), np.ones((n, 3)),
                    np.arange(n), nothing_left(n))


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(list(CONVEX)),
       scale=st.tuples(*[st.floats(1e-2, 1e2)] * 3),
       angles=st.tuples(*[st.floats(0, 360)] * 3),
       distance=st.sampled_from([0.0, 1e-6, 1e3, 1e6, 1e10]),
       seed=st.integers(0, 2 ** 31), log_cos=st.floats(-9, 0))
def test_reflected_rays_never_hit_the_convex_solid_they_leave(tmp_path_factory, kind, scale,
                                                              angles, distance, seed, log_cos):
    """NUMERICS.md §3: hits from 1e-6 to 1e10 from the origin, at incidence cosines down to
    1e-9 (rays aimed past the solid's centre by a random amount): the mirror ray of
    every hit leaves the convex solid and meets nothing."""
    rng = np.random.default_rng(seed)
    at = distance * rng.normal(size=3) / math.sqrt(3)
    world = one_solid(tmp_path_factory.mktemp("s"), CONVEX[kind], scale, angles, at)
    rays = aimed_rays(world, rng, log_cos)
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    assume((hits.inst == 0).sum() > 0)
    frames = surface_frames(rays, hits, world, False)
    reflected = spawn_reflected_rays(rays, frames, world, np.zeros(frames.size, np.bool_))
    after, _, _ = intersect_closest(reflected, world.geometry, True)
    assert (after.inst < 0).all(), after.t[after.inst >= 0]


def object_line(world, o, d):
    """The line o + t d in the torus's object space, exactly (mpmath, from the doubles)."""
    m = [[mpmath.mpf(float(x)) for x in row] for row in world.object_from_world[0]]
    o = [mpmath.mpf(float(x)) for x in o]
    d = [mpmath.mpf(float(x)) for x in d]
    return ([sum(m[a][b] * o[b] for b in range(3)) + m[a][3] for a in range(3)],
            [sum(m[a][b] * d[b] for b in range(3)) for a in range(3)])


@settings(max_examples=80, deadline=None)
@given(tube=st.sampled_from([0.05, 0.3, 0.9]), uniform=st.booleans(),
       scale=st.tuples(*[st.floats(1e-2, 1e2)] * 3),
       angles=st.tuples(*[st.floats(0, 360)] * 3),
       distance=st.sampled_from([0.0, 1e-6, 1e3, 1e6, 1e10]),
       seed=st.integers(0, 2 ** 31), log_cos=st.floats(-9, 0), refract=st.booleans())
def test_rays_spawned_on_a_torus_start_on_their_side_and_meet_only_real_crossings(
        tmp_path_factory, tube, uniform, scale, angles, distance, seed, log_cos, refract):
    """NUMERICS.md §3 on the torus, which is not convex: hits 1e-6 to 1e10 from the
    origin at incidence cosines down to 1e-9; their mirror or refracted rays start
    outside or inside the tube as they should (its exact distance, in mpmath), and a ray
    that meets the torus again meets it where the exact line crosses it ahead of its
    origin (mpmath's roots of the quartic): never the surface it left."""
    rng = np.random.default_rng(seed)
    if uniform:
        scale = (scale[0],) * 3
    at = distance * rng.normal(size=3) / math.sqrt(3)
    world = one_solid(tmp_path_factory.mktemp("t"), f"gr.torus('s', {tube}, 1)", scale, angles,
                      at, "0, 1, 1.5" if refract else "1, 0, 1")
    rays = aimed_rays(world, rng, log_cos)
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    assume((hits.inst == 0).sum() > 0)
    check_spawned_from_torus(world, rays, hits, refract)


def check_spawned_from_torus(world, rays, hits, refract):
    """The mirror or refracted rays of the hits on torus instance 0 start on the side of
    the tube they go to, by its exact distance, and meet the torus only where the exact
    line crosses it (`meets_only_real_crossings`, on mpmath's roots of its quartic)."""
    r = float(world.inst_params[0, 0])
    frames = surface_frames(rays, hits, world, False)
    if refract:
        spawned, _ = spawn_refracted_rays(rays, frames, world)
    else:
        spawned = spawn_reflected_rays(rays, frames, world, np.zeros(frames.size, np.bool_))
    after, _, _ = intersect_closest(spawned, world.geometry, True)
    frame_of = {int(ray): s for s, ray in enumerate(frames.ray)}
    for k in range(spawned.size):
        s = frame_of[int(spawned.path[k] // 3)]  # (a spawned ray's path is 3 path + 1 or 2)
        q0, q1 = object_line(world, spawned.origin[k], spawned.direction[k])
        tube_distance = mpmath.sqrt((mpmath.sqrt(q0[0] ** 2 + q0[1] ** 2) - 1) ** 2
                                    + q0[2] ** 2) - r
        assert (tube_distance < 0) == (refract == bool(frames.entering[s])), \
            (float(tube_distance), frames.scale[s])
        if after.inst[k] >= 0:
            roots = mp_roots(q0, q1, r)
            assert meets_only_real_crossings(after.t[k], roots, frames.scale[s]), \
                (after.t[k], [float(x) for x in roots], frames.scale[s])


@pytest.mark.parametrize("tube", [0.999, 0.9999])
@pytest.mark.parametrize("refract", [False, True])
def test_rays_spawned_beside_a_fat_torus_hole_start_on_their_side(tmp_path, tube, refract):
    """Near the hole of a tube almost as fat as the major radius, the re-projected
    point's distance from the axis, 1 − r(1 − ρ)/d, is a small difference of numbers
    near 1; computed so it lost digits and put spawned origins on the wrong side of the
    tube (about 1% of points on the wall of the hole). Rays down the hole, from its
    axis, at its wall."""
    world = one_solid(tmp_path, f"gr.torus('s', {tube}, 1)", (1, 1, 1), (0, 0, 0), (0, 0, 0),
                      "0, 1, 1.5" if refract else "1, 0, 1")
    rng = np.random.default_rng(8)
    n = 300
    hole = 1.0 - tube
    phi = rng.uniform(0, 2 * math.pi, n)
    start = rng.uniform(0, 0.5 * hole, (n, 1)) * np.c_[np.cos(phi), np.sin(phi), np.zeros(n)]
    lean = rng.uniform(0.1, 0.3, (n, 1)) * hole
    d = np.c_[lean * np.cos(phi)[:, None], lean * np.sin(phi)[:, None], -np.ones((n, 1))]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = RayBatch(start + [0.0, 0.0, 4.0], d, np.full(n, np.inf), np.zeros(n, np.int64),
                    np.ones((n, 3)), np.arange(n), nothing_left(n))
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    assert (hits.inst == 0).sum() > 100  # (the others go through the hole)
    check_spawned_from_torus(world, rays, hits, refract)


@pytest.mark.parametrize("at, away, rungs", [(0.0, 3.0, 1), (1e3, 3.0, 1), (0.0, 1e4, 1),
                                             (0.0, 3.0, 20), (0.0, 1e4, 20)])
def test_rays_leaving_a_csg_solid_start_beyond_a_face_flush_with_theirs(tmp_path, at, away,
                                                                        rungs):
    """A mirror box united with a plane laid 0.5 CSG_TAU of the rays' reach above its top
    (the rays come from `away` sizes off), or with a ladder of 20 such planes, each 0.5
    CSG_TAU above the one below: within csg_hit's clusters of those rays (each crossing
    within CSG_TAU of the one before), so one face (NUMERICS.md §6.1), and they hit the
    box's top. Spawned 64 u off it, a mirror ray would start below the planes, and its
    own sweep, which measures by its smaller size, would find their crossings ahead at
    t ≈ the lift (a self-hit); spawned CSG_SPAWN of the size off, it would still do so
    from far away, and spawned 10 CSG_TAU of its reach off or less, it would start
    inside the ladder (10-12 CSG_TAU of each ray's own reach deep). Every mirror ray
    meets nothing."""
    size = max(1.0, at)
    lift = 0.5 * CSG_TAU * (size + 2 * away * size)
    text = f"""m = gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, 1, 0, 1)
root = gr.node('root')
box = gr.cube('box')
box:translate(-0.5, 0, -0.5)
s = box
for k = 1, {rungs} do
  lid = gr.plane('lid' .. k)
  lid:scale(0.5, 1, 0.5)
  lid:translate(0, 1 + k * {lift / size!r}, 0)
  s = gr.csg('s' .. k, 'u', s, lid)
end
s:scale({size}, {size}, {size})
s:translate({at}, {at / 3}, {-at / 2})
s:set_material(m)
root:add_child(s)
gr.render(root, 'out.png', 1, 1, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 40, {{0, 0, 0}}, {{}})
"""
    (tmp_path / "flush.lua").write_text(text)
    world = build_world(load_scene(tmp_path / "flush.lua", echo=lambda *a: None)[0])
    rng = np.random.default_rng(3)
    n = 200
    top = np.array([at, at / 3 + size, -at / 2])
    aim = top + size * np.c_[rng.uniform(-0.4, 0.4, n), np.zeros(n), rng.uniform(-0.4, 0.4, n)]
    d = np.c_[rng.uniform(-0.5, 0.5, n), -np.ones(n), rng.uniform(-0.5, 0.5, n)]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = ray_batch(aim - away * size * d, d, np.full(n, np.inf))
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    assert (hits.inst == 0).all()
    frames = surface_frames(rays, hits, world, False)
    reflected = spawn_reflected_rays(rays, frames, world, np.zeros(frames.size, np.bool_))
    after, _, _ = intersect_closest(reflected, world.geometry, True)
    assert (after.inst < 0).all(), after.t[after.inst >= 0]


# ------------------------------------------------------------------ shading normals

def unit(v):
    return v / np.linalg.norm(v)


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(-1, 1)] * 9), st.floats(-12, 0))
# (n nearly in the plane of w and g, w 1e-12 above the surface: rounding leaves the half
# vector's mirror ray 1.1 t below the surface, and g is used)
@example((0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -6.642167412290916e-09, 0.2857819514967053,
          0.6375477199333439), -11.993423342426127)
def test_a_leaning_normal_is_tilted_until_its_mirror_ray_clears_the_surface(xs, log_up):
    """keep_reflection_above: g the geometric normal, w toward the viewer at any height
    above the surface down to 1e-12, n a shading normal on g's side. Its result is unit;
    where the mirror direction of w about n already rises t = min(0.9 w·g, 0.01), it is n
    itself, bit for bit; elsewhere the new mirror direction rises at least t/2, and
    where w rises 1e-6 or more (the half vector of w and a mirror direction of the
    opposite azimuth loses about u / w·g to cancellation) exactly t, keeping the old
    one's azimuth about g."""
    g = unit(np.array(xs[:3]) + [0.0, 0.0, 1e-3])
    tangent = unit(np.cross(g, unit(np.array(xs[3:6]) + [1e-3, 0.0, 0.0])))
    up = 10.0 ** log_up
    w = unit(up * g + math.sqrt(1 - up * up) * tangent)
    n = np.array(xs[6:9])
    n = n - min(0.0, n @ g - 1e-3) * g  # on g's side
    assume(np.linalg.norm(n) > 1e-3)
    n = unit(n)
    m = np.array(keep_reflection_above(*n, *g, *w))
    t = min(0.9 * (w @ g), 0.01)
    r = 2 * (n @ w) * n - w
    r2 = 2 * (m @ w) * m - w
    assert abs(np.linalg.norm(m) - 1) < 1e-12
    if r @ g >= t:
        assert (m == n).all()
        return
    assert r2 @ g >= 0.5 * t
    if w @ g < 1e-6:
        return
    assert abs(r2 @ g - t) < 1e-9
    flat, flat2 = r - (r @ g) * g, r2 - (r2 @ g) * g
    if np.linalg.norm(flat) > 1e-6:
        assert np.linalg.norm(np.cross(flat, flat2)) < 1e-6 * np.linalg.norm(flat2) and flat @ flat2 > 0
    assert m @ g > 0 and m @ w >= 0


def frames_of(world, rays, textured):
    """The surface frames of the rays' closest hits, bump maps applied if `textured`."""
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    frames = surface_frames(rays, hits, world, not textured)
    if textured:
        apply_textures(hits, frames, world)
    return frames


def mirror_rays_of(world, rays, textured):
    """The mirror rays of the hits, with the frames they leave."""
    frames = frames_of(world, rays, textured)
    return frames, spawn_reflected_rays(rays, frames, world, np.zeros(frames.size, np.bool_))


def grazing_rays(centre, radius, n, rng):
    """Rays at a ball, most aimed near its silhouette."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    side = np.cross(d, rng.normal(size=3))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    reach = radius * (1 - 10.0 ** rng.uniform(-6, 0, (n, 1)))
    origin = centre + reach * side - 4 * radius * d
    return ray_batch(origin, d, np.full(n, np.inf))


LEANING_NORMALS = ["bumped ball", "smooth mesh"]


def leaning_normals(tmp_path, surface, material):
    """A ball with a strong noise bump map, or an octahedron shaded with interpolated
    normals (-p), of the material's reflective, refractive and ior; near their
    silhouettes these normals lean away from the viewer. (world, 4000 rays most of which
    graze it, whether its frames need textures applied)."""
    if surface == "bumped ball":
        text = (f"m = gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, {material})\n"
                "m:set_bump(gr.simplenoise_texture({0.06, 0.06, 0.06}, {0, 0, 0}, 'l', 6))\n"
                "s = gr.nh_sphere('s', {0, 0, 0}, 1)\n")
    else:
        text = (f"m = gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, {material})\n"
                "s = gr.mesh('s', 'octahedron.obj')\n")
        corners = "".join(f"v {' '.join(str(float(c)) for c in v)}\n" for v in np.vstack([np.eye(3), -np.eye(3)]))
        faces = "".join(  # each octant's face, counter-clockwise seen from outside
            f"f {x} {y} {z}\n" if ((x > 3) + (y > 3) + (z > 3)) % 2 == 0 else f"f {x} {z} {y}\n"
            for x in (1, 4) for y in (2, 5) for z in (3, 6))
        (tmp_path / "octahedron.obj").write_text(corners + faces)
    text += ("s:set_material(m)\nroot = gr.node('root')\nroot:add_child(s)\n"
             "gr.render(root, 'out.png', 1, 1, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 40, {0, 0, 0}, {})\n")
    (tmp_path / "scene.lua").write_text(text)
    world = build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])
    # (the octahedron's faces are 0.58 from its centre, its corners 1)
    reach = 1.0 if surface == "bumped ball" else 0.6
    return world, grazing_rays(np.zeros(3), reach, 4000, np.random.default_rng(5)), surface == "bumped ball"


@pytest.mark.parametrize("surface", LEANING_NORMALS)
def test_mirror_rays_of_leaning_normals_leave_above_the_surface(tmp_path, surface):
    """A mirror ball with a bump map, a mirror octahedron shaded with interpolated
    normals: the mirror ray about their leaning normals ran into the surface (a dark
    rim). Every mirror ray now rises at least half of min(0.9 wo·ng, 0.01) above the
    surface it leaves."""
    world, rays, textured = leaning_normals(tmp_path, surface, "1, 0, 1")
    frames, mirror = mirror_rays_of(world, rays, textured)
    assert frames.size > 1000 and mirror.size == frames.size
    rise = np.einsum("ij,ij->i", mirror.direction, frames.ng)
    t = np.minimum(0.9 * np.einsum("ij,ij->i", frames.wo, frames.ng), 0.01)
    assert (rise >= 0.5 * t).all(), (rise - t).min()
    leaning = np.einsum("ij,ij->i", frames.n, frames.ng) < 1 - 1e-9
    assert leaning.sum() > 100  # (the normals lean: the test means something)


@pytest.mark.parametrize("tube", [0.999, 0.9999])
def test_points_by_a_fat_torus_hole_are_reprojected_onto_it_to_their_rounding(tube):
    """`reproject` moves points 1e-12 off the wall of the hole onto the torus to within
    64 u of their own size (mpmath's distance), where the new distance from the axis is
    a small difference 1 − r(1 − ρ)/d of numbers near 1."""
    rng = np.random.default_rng(2)
    nothing, no_triangles = np.zeros((1, 3)), np.zeros((1, 3), np.int32)
    for _ in range(2000):
        theta, phi = rng.uniform(0, 2 * math.pi), math.pi + rng.uniform(-0.3, 0.3)
        ring = 1 + tube * math.cos(phi)
        p = np.array([ring * math.cos(theta), ring * math.sin(theta), tube * math.sin(phi)])
        p *= 1 + 1e-12 * rng.normal()
        q = reproject(TORUS, 0, *p, tube, 0.0, 0.0, 0.0, nothing, no_triangles, 0)
        x, y, z = (mpmath.mpf(c) for c in q)
        off = abs(mpmath.sqrt((mpmath.sqrt(x * x + y * y) - 1) ** 2 + z * z) - tube)
        assert off <= 64 * 2.0 ** -53 * max(abs(c) for c in q), (p, q, float(off))
