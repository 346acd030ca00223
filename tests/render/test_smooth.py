"""-p: shading normals interpolated from vertex normals (OBJ `vn`, or averaged
face normals when the file has none)."""
import numpy as np

from rtpy.lua.runtime import load_scene
from rtpy.render.loop import render
from rtpy.render.options import RenderOptions

# one triangle facing the camera (+z), corners' normals tilted outwards
OBJ = """v -1 -1 0
v 1 -1 0
v 0 1 0
vn -0.5 -0.5 1
vn 0.5 -0.5 1
vn 0 0.6 1
f 1//1 2//2 3//3
"""
SCENE = """
m = gr.material({0.8, 0.8, 0.8}, {0, 0, 0}, 0)
root = gr.node('root')
t = gr.mesh('t', 'tri.obj')
t:set_material(m)
root:add_child(t)
l = gr.light({0, 0, 10}, {1, 1, 1}, {1, 0, 0})
gr.render(root, 'out.png', 21, 21, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 30, {0, 0, 0}, {l})
"""


def test_smooth_shading_uses_the_interpolated_vertex_normal(tmp_path):
    (tmp_path / "tri.obj").write_text(OBJ)
    (tmp_path / "scene.lua").write_text(SCENE)
    job = load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0]
    flat, _ = render(job, RenderOptions())
    smooth, _ = render(job, RenderOptions(smooth=True))
    # the centre ray meets the triangle at (0, 0, 0): barycentrics from the corners
    a, b, c = np.array([-1, -1.0]), np.array([1, -1.0]), np.array([0, 1.0])
    m = np.column_stack([b - a, c - a])
    b1, b2 = np.linalg.solve(m, -a)
    normals = np.array([[-0.5, -0.5, 1], [0.5, -0.5, 1], [0, 0.6, 1]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    n = (1 - b1 - b2) * normals[0] + b1 * normals[1] + b2 * normals[2]
    n /= np.linalg.norm(n)
    l = np.array([0, 0, 10.0]) / 10.0  # light straight ahead of the hit point
    np.testing.assert_allclose(smooth[10, 10], 0.8 * (n @ l), rtol=1e-9)
    np.testing.assert_allclose(flat[10, 10], 0.8, rtol=1e-9)  # face normal (0, 0, 1)
    assert np.abs(smooth - flat).max() > 0.05
