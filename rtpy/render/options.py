"""RenderOptions: every choice the command line (or a Python caller) makes."""
from dataclasses import dataclass

MAX_SEED = 2 ** 31 - 1  # the largest --seed (seed · sampling.DIMENSIONS fits an int64)


@dataclass(frozen=True)
class RenderOptions:
    """antialias: -a level 0-3 (an n×n grid per pixel, n = 2^level);
    depth: -d 0-10 recursion depth of reflected and refracted rays;
    shadow_grid: -s 0-10 shadow rays per area light side;
    partial_writes: False with -f; use_bounds: False with -n (brute force);
    smooth: -p interpolated vertex normals; size: (w, h) overriding the scene's;
    output: a path overriding the scene's file name; quiet: no progress;
    seed: --seed, which of the equally deterministic jitter patterns (0 to
    MAX_SEED)."""
    antialias: int = 0
    depth: int = 0
    shadow_grid: int = 1
    partial_writes: bool = True
    use_bounds: bool = True
    smooth: bool = False
    size: tuple[int, int] | None = None
    output: str | None = None
    quiet: bool = False
    seed: int = 0
