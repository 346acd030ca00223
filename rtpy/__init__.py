"""rtpy: a teaching ray tracer for CS488-style Lua scenes.

    from rtpy import load_scene, render_job, RenderOptions
    job = load_scene("scenes/demo.lua")[0]
    image, stats = render_job(job, RenderOptions(antialias=1))

(`render_job` is rtpy.render.loop.render; the plain name `render` belongs to the
rtpy.render package.) The names load lazily, so `rtpy --help` and usage errors
do not import numba.
"""
_PUBLIC = {"load_scene": "rtpy.lua.runtime", "SceneError": "rtpy.lua.runtime",
           "render_job": "rtpy.render.loop", "RenderOptions": "rtpy.render.options"}
__all__ = list(_PUBLIC)


def __getattr__(name):
    if name in _PUBLIC:
        import importlib
        return getattr(importlib.import_module(_PUBLIC[name]), "render" if name == "render_job" else name)
    raise AttributeError(f"module 'rtpy' has no attribute {name!r}")
