"""The gr table: every function and method a scene can call, with its checks.

Each function takes the raw Lua arguments, checks them (args.py) and returns
(kind, object) where kind says how Lua wraps the result ('node', 'material',
'light' or None). Reference: docs/lua-api.md.
"""
from pathlib import Path

import numpy as np

from ..compile.flatten import flatten
from ..scene import transforms
from ..scene.camera import Camera, CameraError
from ..scene.job import RenderJob
from ..scene.nodes import (BOX, CONE, CSG, CSG_OPS, CYLINDER, MAX_CSG_PRIMITIVES, MESH, PLANE,
                           SPHERE, TORUS, Material, MeshData, Node, PlaneLight, PointLight)
from ..scene.obj import ObjError, polygon_of, read_obj, triangulate
from ..scene.textures import (CHECKERBOARD, LOCAL, MARBLE, SIMPLENOISE, WOODGRAIN, WORLD,
                              BitmapTexture, SolidTexture)
from . import args as a
from .args import ArgError
from .sandbox import Sandbox

IOR_RANGE = (1e-3, 1e3)  # the refractive indices rr_material takes (glass 1.5, diamond 2.4)


class GrApi:
    """The Python side of gr for one scene run; collects render jobs."""

    def __init__(self, sandbox: Sandbox, era_detector, forced_era: str | None):
        self.sandbox = sandbox
        self.era = era_detector
        self.forced_era = forced_era
        self.jobs: list[RenderJob] = []
        self.bitmaps: dict = {}  # path -> BitmapTexture, each file read once

    FUNCTIONS = ("node", "joint", "sphere", "cube", "nh_sphere", "nh_box", "mesh",
                 "material", "light", "render", "rr_material", "planelight",
                 "cylinder", "cone", "torus", "plane", "csg", "fullmesh",
                 "bitmap_texture", "checkerboard_texture", "simplenoise_texture",
                 "woodgrain_texture", "marble_texture")
    METHODS = {
        "node": ("add_child", "set_material", "translate", "scale", "rotate", "render"),
        "material": ("set_texture", "set_bump"),
        "light": (),
        "texture": (),
    }

    # -- nodes ---------------------------------------------------------------
    def node(self, where, *args):
        a.count(args, ["name"])
        return "node", Node(a.string(args[0], a.label(1, "name")))

    def joint(self, where, *args):
        a.count(args, ["name", "x_range", "y_range"])
        name = a.string(args[0], a.label(1, "name"))
        for i, what in ((1, "x_range"), (2, "y_range")):
            a.vec3(args[i], a.label(i + 1, what + " {min, init, max}"))
        return "node", Node(name)

    def sphere(self, where, *args):
        a.count(args, ["name"])
        return "node", Node(a.string(args[0], a.label(1, "name")), primitive=SPHERE)

    def cube(self, where, *args):
        a.count(args, ["name"])
        return "node", Node(a.string(args[0], a.label(1, "name")), primitive=BOX)

    def nh_sphere(self, where, *args):
        a.count(args, ["name", "centre", "radius"])
        name = a.string(args[0], a.label(1, "name"))
        centre = a.vec3(args[1], a.label(2, "centre"))
        radius = a.positive(args[2], a.label(3, "radius"))
        m = transforms.translation(*centre) @ transforms.scaling(radius, radius, radius)
        return "node", Node(name, primitive=SPHERE, primitive_matrix=m)

    def nh_box(self, where, *args):
        a.count(args, ["name", "corner", "size"])
        name = a.string(args[0], a.label(1, "name"))
        corner = a.vec3(args[1], a.label(2, "corner"))
        size = a.positive(args[2], a.label(3, "size"))
        m = transforms.translation(*corner) @ transforms.scaling(size, size, size)
        return "node", Node(name, primitive=BOX, primitive_matrix=m)

    def cylinder(self, where, *args):
        """Along +z from 0 to height; the radius runs linearly from base to top. The
        height and the larger radius become the shape's matrix (a z and an x-y scale);
        the radii over the larger one are its parameters (shapes/cylinder.py)."""
        a.count(args, ["name", "base_radius", "top_radius", "height"])
        name = a.string(args[0], a.label(1, "name"))
        r0 = a.non_negative(args[1], a.label(2, "base_radius"))
        r1 = a.non_negative(args[2], a.label(3, "top_radius"))
        height = a.positive(args[3], a.label(4, "height"))
        rm = max(r0, r1)
        if rm == 0.0:
            raise ArgError("argument 2 (base_radius) and argument 3 (top_radius) "
                           "are both 0: the cylinder would be a line")
        m = transforms.scaling(rm, rm, height)
        return "node", Node(name, primitive=CYLINDER, params=(r0 / rm, r1 / rm, 0.0, 0.0),
                            primitive_matrix=m)

    def cone(self, where, *args):
        a.count(args, ["name"])
        return "node", Node(a.string(args[0], a.label(1, "name")), primitive=CONE)

    def torus(self, where, *args):
        """In the x-y plane around z. The major radius becomes the shape's matrix (a
        uniform scale); tube/major is its parameter (shapes/torus.py)."""
        a.count(args, ["name", "tube_radius", "major_radius"])
        name = a.string(args[0], a.label(1, "name"))
        tube = a.positive(args[1], a.label(2, "tube_radius"))
        major = a.positive(args[2], a.label(3, "major_radius"))
        if tube > major:
            raise ArgError(f"argument 2 (tube_radius) must not exceed argument 3 "
                           f"(major_radius), got {tube:g} > {major:g} (a spindle torus "
                           f"is not supported)")
        m = transforms.scaling(major, major, major)
        return "node", Node(name, primitive=TORUS, params=(tube / major, 0.0, 0.0, 0.0),
                            primitive_matrix=m)

    def plane(self, where, *args):
        a.count(args, ["name"])
        return "node", Node(a.string(args[0], a.label(1, "name")), primitive=PLANE)

    def csg(self, where, *args):
        """A boolean of two solids: 'u' union, 'i' intersection, 'd' difference (a
        minus b). Operands are geometry nodes of primitives other than meshes (a mesh
        need not be closed, so it has no inside), or CSG nodes."""
        a.count(args, ["name", "op", "a", "b"])
        name = a.string(args[0], a.label(1, "name"))
        given = a.string(args[1], a.label(2, "op"))
        op = given.lower()
        if op not in CSG_OPS:
            raise ArgError(f"argument 2 (op) must be 'u' (union), 'i' (intersection) or "
                           f"'d' (difference), got {given!r}")
        operands = []
        for i, what in ((3, "a"), (4, "b")):
            node = a.instance_of(args[i - 1], Node, a.label(i, what), "a primitive or CSG node")
            if node.primitive is None:
                raise ArgError(f"{a.label(i, what)} must be a primitive or CSG node, got the "
                               f"transform node {node.name!r}")
            if node.primitive == MESH:
                raise ArgError(f"{a.label(i, what)} is the mesh {node.name!r}: a mesh has no "
                               f"inside that CSG could rely on; use solid primitives")
            if node.children:  # (children added later are reported at gr.render)
                raise ArgError(f"{a.label(i, what)} {node.name!r} has children (add_child); "
                               f"an operand is one primitive or CSG node")
            operands.append(node)
        primitives = sum(_primitives(node) for node in operands)
        if primitives > MAX_CSG_PRIMITIVES:
            raise ArgError(f"the solid would have {primitives} primitives; a CSG tree may have "
                           f"at most {MAX_CSG_PRIMITIVES}")
        return "node", Node(name, primitive=CSG, csg_op=op, operands=tuple(operands))

    def mesh(self, where, *args):
        if len(args) == 2:
            name = a.string(args[0], a.label(1, "name"))
            filename = a.string(args[1], a.label(2, "OBJ file name"))
            path = self._existing_file(filename, "argument 2", "OBJ file", "an OBJ file")
            try:
                data = read_obj(path)
            except ObjError as e:
                raise ArgError(str(e)) from None
            self.era.add("2015", "gr.mesh with an OBJ file name", where)
        elif len(args) == 3:
            name = a.string(args[0], a.label(1, "name"))
            data = self._table_mesh(args[1], args[2])
            self.era.add("2005", "gr.mesh with Lua tables of vertices and faces", where)
        else:
            raise ArgError("expects (name, 'file.obj') or (name, vertices, faces), "
                           f"got {len(args)} arguments")
        return "node", Node(name, primitive=MESH, mesh=data)

    def _existing_file(self, filename: str, label: str, what: str, a_what: str) -> Path:
        """The file beside the scene that a gr call reads, or an ArgError that says it
        is a folder, or missing (and where it was looked for)."""
        path = self.sandbox.resolve(filename)
        if path.is_dir():
            raise ArgError(f"{label}: {path} is a folder, not {a_what}")
        if not path.is_file():
            raise ArgError(f"{label}: {what} not found (tried {path})")
        return path

    @staticmethod
    def _table_mesh(lua_verts, lua_faces) -> MeshData:
        label_v, label_f = a.label(2, "vertices"), a.label(3, "faces")
        verts = [a.vec3(v, f"{label_v}[{i}]") for i, v in enumerate(a.sequence(lua_verts, label_v), 1)]
        if not verts:
            raise ArgError(f"{label_v} is empty")
        faces = []
        for i, face in enumerate(a.sequence(lua_faces, label_f), 1):
            here = f"{label_f}[{i}]"
            idx = [a.integer(x, f"{here}[{j}]", 0, len(verts) - 1)
                   for j, x in enumerate(a.sequence(face, here), 1)]
            if len(idx) < 3:
                raise ArgError(f"{here} must have at least 3 vertex indices, got {len(idx)}")
            faces.append(idx)
        if not faces:
            raise ArgError(f"{label_f} is empty")
        return MeshData(np.array(verts, dtype=np.float64).reshape(-1, 3), triangulate(faces),
                        polygon=polygon_of(faces))

    def fullmesh(self, where, *args):
        """gr.fullmesh(name, generate_normals, verts, uvs, normals, vert_faces, uv_faces,
        normal_faces): a mesh with texture coordinates and vertex normals. Indices
        count from 0, as gr.mesh's tables do; uv_faces and normal_faces are empty or
        give every face's corners. With generate_normals the normals are the
        area-weighted averages of the faces around each vertex (any given are
        unused). The normals are interpolated under -p, as every mesh's are."""
        a.count(args, ["name", "generate_normals", "verts", "uvs", "normals", "vert_faces",
                       "uv_faces", "normal_faces"])
        name = a.string(args[0], a.label(1, "name"))
        generate = a.boolean(args[1], a.label(2, "generate_normals"))
        verts = self._points(args[2], a.label(3, "verts"), 3)
        uvs = self._points(args[3], a.label(4, "uvs"), 2)
        normals = self._points(args[4], a.label(5, "normals"), 3)
        faces = self._faces(args[5], a.label(6, "vert_faces"), len(verts), None)
        if not faces:
            raise ArgError(f"{a.label(6, 'vert_faces')} is empty")
        uv_faces = self._faces(args[6], a.label(7, "uv_faces"), len(uvs), faces)
        normal_faces = self._faces(args[7], a.label(8, "normal_faces"), len(normals), faces)
        mesh = MeshData(np.array(verts, np.float64).reshape(-1, 3), triangulate(faces),
                        polygon=polygon_of(faces))
        if uv_faces:
            mesh.uvs, mesh.uv_index = np.array(uvs, np.float64), triangulate(uv_faces)
        if normal_faces and not generate:
            mesh.normals = np.array(normals, np.float64)
            mesh.normal_index = triangulate(normal_faces)
        return "node", Node(name, primitive=MESH, mesh=mesh)

    @staticmethod
    def _points(value, label: str, size: int) -> list:
        points = []
        for i, p in enumerate(a.sequence(value, label), 1):
            here = f"{label}[{i}]"
            items = a.sequence(p, here)
            if len(items) != size:
                raise ArgError(f"{here} must have exactly {size} numbers, got {len(items)}")
            points.append([a.number(x, f"{here}[{j}]") for j, x in enumerate(items, 1)])
        return points

    @staticmethod
    def _faces(value, label: str, count: int, like: list | None) -> list:
        """Faces of 0-based indices below count; with `like`, none at all or one per
        face of `like` with as many corners."""
        faces = []
        for i, face in enumerate(a.sequence(value, label), 1):
            here = f"{label}[{i}]"
            if count == 0:
                raise ArgError(f"{here} refers to a list that is empty")
            idx = [a.integer(x, f"{here}[{j}]", 0, count - 1)
                   for j, x in enumerate(a.sequence(face, here), 1)]
            if len(idx) < 3:
                raise ArgError(f"{here} must have at least 3 indices, got {len(idx)}")
            faces.append(idx)
        if like is not None and faces:
            if len(faces) != len(like):
                raise ArgError(f"{label} must be empty or have one face per vert_faces face "
                               f"({len(like)}), got {len(faces)}")
            for i, (f, g) in enumerate(zip(faces, like), 1):
                if len(f) != len(g):
                    raise ArgError(f"{label}[{i}] has {len(f)} corners, but vert_faces[{i}] "
                                   f"has {len(g)}")
        return faces

    # -- textures (manual §3.6) ------------------------------------------------
    def bitmap_texture(self, where, *args):
        a.count(args, ["file"])
        filename = a.string(args[0], a.label(1, "file"))
        path = self._existing_file(filename, "argument 1 (file)", "texture file", "an image")
        if path not in self.bitmaps:
            self.bitmaps[path] = BitmapTexture(filename, read_image(path))
        return "texture", self.bitmaps[path]

    def checkerboard_texture(self, where, *args):
        return "texture", self._solid(CHECKERBOARD, 2, args)

    def simplenoise_texture(self, where, *args):
        return "texture", self._solid(SIMPLENOISE, 2, args)

    def woodgrain_texture(self, where, *args):
        return "texture", self._solid(WOODGRAIN, 2, args)

    def marble_texture(self, where, *args):
        return "texture", self._solid(MARBLE, 3, args)

    @staticmethod
    def _solid(kind: int, n_colours: int, args: tuple) -> SolidTexture:
        names = [f"colour{k}" for k in range(1, n_colours + 1)] + ["coord_system", "scale"]
        if kind == MARBLE:
            names += ["stripes_per_unit", "octaves"]
        a.count(args, names)
        colours = tuple(a.vec3(args[k], a.label(k + 1, names[k])) for k in range(n_colours))
        k = n_colours
        given = a.string(args[k], a.label(k + 1, "coord_system"))
        if given.lower() not in ("l", "w"):
            raise ArgError(f"{a.label(k + 1, 'coord_system')} must be 'l' (local) or 'w' "
                           f"(world), got {given!r}")
        space = LOCAL if given.lower() == "l" else WORLD
        scale = a.positive(args[k + 1], a.label(k + 2, "scale"))
        if scale > MAX_TEXTURE_SCALE:  # (a point times it overflowed: NaN colours, black)
            raise ArgError(f"{a.label(k + 2, 'scale')} must be at most {MAX_TEXTURE_SCALE:g}, "
                           f"got {scale:g}")
        stripes, octaves = 0.0, 0
        if kind == MARBLE:
            stripes = a.number(args[k + 2], a.label(k + 3, "stripes_per_unit"))
            if abs(stripes) > MAX_TEXTURE_SCALE:
                raise ArgError(f"{a.label(k + 3, 'stripes_per_unit')} must be at most "
                               f"{MAX_TEXTURE_SCALE:g} either way, got {stripes:g}")
            octaves = a.integer(args[k + 3], a.label(k + 4, "octaves"), 0, 16)
        return SolidTexture(kind, colours, space, scale, stripes, octaves)

    # -- materials and lights ------------------------------------------------
    def material(self, where, *args):
        a.count(args, ["kd", "ks", "shininess"])
        kd = a.vec3(args[0], a.label(1, "kd"))
        ks = a.vec3(args[1], a.label(2, "ks"))
        shininess = a.non_negative(args[2], a.label(3, "shininess"))
        return "material", Material(kd, ks, shininess)

    def rr_material(self, where, *args):
        a.count(args, ["kd", "ks", "shininess", "reflective", "refractive", "ior"])
        kd = a.vec3(args[0], a.label(1, "kd"))
        ks = a.vec3(args[1], a.label(2, "ks"))
        shininess = a.non_negative(args[2], a.label(3, "shininess"))
        reflective = a.fraction(args[3], a.label(4, "reflective"))
        refractive = a.fraction(args[4], a.label(5, "refractive"))
        ior = a.number(args[5], a.label(6, "ior"))
        if not IOR_RANGE[0] <= ior <= IOR_RANGE[1]:  # (beyond, Snell's law overflows: NaN pixels)
            raise ArgError(f"{a.label(6, 'ior')} must be from {IOR_RANGE[0]:g} to "
                           f"{IOR_RANGE[1]:g}, got {a.describe(args[5])}")
        return "material", Material(kd, ks, shininess, reflective, refractive, ior)

    def planelight(self, where, *args):
        a.count(args, ["p1", "p2", "p3", "colour", "falloff"])
        p1, p2, p3 = (a.vec3(args[i], a.label(i + 1, f"p{i + 1}")) for i in range(3))
        colour = a.vec3(args[3], a.label(4, "colour"))
        falloff = self._falloff(args[4], a.label(5, "falloff {c0, c1, c2}"))
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            e1, e2 = np.subtract(p2, p1), np.subtract(p3, p1)
            area = np.linalg.norm(np.cross(e1, e2))
        if not np.isfinite(area):
            raise ArgError("p1, p2 and p3 are too far apart: the light's area overflows")
        if not area > 0:
            # (each edge over its largest coordinate: collinear, or only too small?)
            scaled = [e / np.abs(e).max() for e in (e1, e2) if np.abs(e).max() > 0]
            if len(scaled) == 2 and np.linalg.norm(np.cross(*scaled)) > 1e-12:
                raise ArgError("p1, p2 and p3 are too close together: the light's area "
                               "underflows to 0")
            raise ArgError("p1, p2 and p3 must span a parallelogram (they are collinear)")
        return "light", PlaneLight(p1, p2, p3, colour, falloff)

    @staticmethod
    def _falloff(value, label):
        falloff = a.vec3(value, label)
        if min(falloff) < 0 or max(falloff) <= 0:
            raise ArgError(f"{label} must be non-negative and not all zero")
        return falloff

    def light(self, where, *args):
        a.count(args, ["position", "colour", "falloff"])
        position = a.vec3(args[0], a.label(1, "position"))
        colour = a.vec3(args[1], a.label(2, "colour"))
        falloff = self._falloff(args[2], a.label(3, "falloff {c0, c1, c2}"))
        return "light", PointLight(position, colour, falloff)

    # -- render --------------------------------------------------------------
    RENDER_ARGS = ["root", "file", "width", "height", "eye", "view", "up", "fov",
                   "ambient", "lights"]

    def render(self, where, *args):
        a.count(args, self.RENDER_ARGS)
        root = a.instance_of(args[0], Node, a.label(1, "root"), "a node")
        return self._render(root, args[1:], first=2)

    def _render(self, root: Node, args: tuple, first: int):
        """gr.render(root, ...) and root:render(...): args start at `file`."""
        def label(i):  # i indexes RENDER_ARGS[1:]
            return a.label(first + i, self.RENDER_ARGS[1 + i])
        output = a.string(args[0], label(0))
        if "\0" in output:
            raise ArgError(f"{label(0)} holds a NUL character, which no file name may")
        width = a.integer(args[1], label(1), 1, 16384)
        height = a.integer(args[2], label(2), 1, 16384)
        eye, view, up = (a.vec3(args[i], label(i)) for i in (3, 4, 5))
        fov = a.number(args[6], label(6))
        if not 0 < fov < 180:
            raise ArgError(f"{label(6)} must be between 0 and 180 degrees, got {fov:g}")
        ambient = a.vec3(args[7], label(7))
        lights = tuple(a.instance_of(x, (PointLight, PlaneLight), f"{label(8)}[{i}]", "a light")
                       for i, x in enumerate(a.sequence(args[8], label(8)), 1))
        try:
            camera = Camera.look(eye, view, up, fov)
        except CameraError as e:
            raise ArgError(f"{label(self.RENDER_ARGS.index(e.argument) - 1)} {e}") from None
        era, reason = (self.forced_era, "forced by --era") if self.forced_era else self.era.decide()
        self.jobs.append(RenderJob(output, width, height, camera, ambient, lights,
                                   tuple(flatten(root, era)), era, reason,
                                   str(self.sandbox.scene_path)))
        return None, None

    # -- methods -------------------------------------------------------------
    def node_add_child(self, node, *args):
        a.count(args, ["child"])
        node.children.append(a.instance_of(args[0], Node, a.label(1, "child"), "a node"))

    def node_set_material(self, node, *args):
        a.count(args, ["material"])
        node.material = a.instance_of(args[0], Material, a.label(1, "material"), "a material")

    def node_translate(self, node, *args):
        a.count(args, ["x", "y", "z"])
        node.ops.append(transforms.translation(
            *(a.number(v, a.label(i, n)) for i, (v, n) in enumerate(zip(args, "xyz"), 1))))

    def node_scale(self, node, *args):
        a.count(args, ["x", "y", "z"])
        factors = [a.number(v, a.label(i, n)) for i, (v, n) in enumerate(zip(args, "xyz"), 1)]
        if 0.0 in factors:
            raise ArgError("a scale factor of 0 flattens the node to nothing")
        node.ops.append(transforms.scaling(*factors))

    def node_rotate(self, node, *args):
        a.count(args, ["axis", "degrees"])
        axis = a.string(args[0], a.label(1, "axis"))
        if axis.lower() not in ("x", "y", "z"):
            raise ArgError(f"argument 1 (axis) must be 'x', 'y' or 'z', got {axis!r}")
        node.ops.append(transforms.rotation(axis, a.number(args[1], a.label(2, "degrees"))))

    def material_set_texture(self, material, *args):
        a.count(args, ["texture"])
        material.texture = a.instance_of(args[0], (BitmapTexture, SolidTexture),
                                         a.label(1, "texture"), "a texture")

    def material_set_bump(self, material, *args):
        a.count(args, ["texture"])
        material.bump = a.instance_of(args[0], (BitmapTexture, SolidTexture),
                                      a.label(1, "texture"), "a texture")

    def node_render(self, node, *args):
        a.count(args, self.RENDER_ARGS[1:])
        return self._render(node, args, first=1)


MAX_TEXTURE_SCALE = 1e100  # a solid texture's pattern per unit: far beyond any visible one


def _grey_to_8bit(values: np.ndarray, mode: str, rows: int = 1024) -> np.ndarray:
    """A 16-bit, 32-bit or float grey image as bytes (0-65535 or 0.0-1.0 to 0-255,
    NaN as black), `rows` at a time: the whole image in float64 at once took 8 bytes
    a pixel several times over (a 330 KB file of 169 M pixels: 5 GB)."""
    full = 1.0 if mode == "F" else 65535.0
    out = np.empty(values.shape, np.uint8)
    for r in range(0, len(values), rows):
        grey = np.nan_to_num(values[r:r + rows].astype(np.float64) / full, nan=0.0)
        out[r:r + rows] = np.rint(255.0 * np.clip(grey, 0.0, 1.0))
    return out


def read_image(path) -> np.ndarray:
    """An image file as (h, w, 3) uint8, top row first (Pillow reads every common
    format; a grey or palette image becomes RGB, alpha is dropped, and a 16-bit or
    floating-point grey one is scaled to 8 bits: Pillow's own conversion would clip
    it at 255). Not EPS: Pillow reads it by running Ghostscript, and a scene may not
    run programs."""
    import warnings

    from PIL import Image, ImageOps, UnidentifiedImageError
    Image.init()
    readable = [f for f in Image.OPEN if f != "EPS"]
    size = None
    try:
        with warnings.catch_warnings():
            # (Pillow warns of a 'decompression bomb' from 89 M pixels, as it opens the
            # file, and refuses one from 179 M, which is reported below; and of a
            # photo's corrupt EXIF data, which changes nothing read here)
            warnings.simplefilter("ignore")
            with Image.open(path, formats=readable) as opened:
                size = opened.size
                image = ImageOps.exif_transpose(opened)  # (a photo's camera orientation)
                image.load()
            if image.mode.startswith("I") or image.mode == "F":
                rgb = np.repeat(_grey_to_8bit(np.asarray(image), image.mode)[..., None], 3, axis=2)
            else:
                rgb = np.asarray(image.convert("RGB"), dtype=np.uint8)
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as e:
        why = str(e).replace(f" '{path}'", "")  # (Pillow's message repeats the path)
        raise ArgError(f"argument 1 (file): cannot read the image {path} ({why})") from None
    except MemoryError:
        pixels = f"{size[0]}×{size[1]} pixels, " if size else ""
        raise ArgError(f"argument 1 (file): cannot read the image {path} ({pixels}more than "
                       "the memory left)") from None
    return np.ascontiguousarray(rgb)


def _primitives(node: Node) -> int:
    """How many primitives a CSG operand holds."""
    return sum(map(_primitives, node.operands)) if node.primitive == CSG else 1
