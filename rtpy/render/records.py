"""Records of arrays that stages pass to each other, declared once."""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RayBatch:
    """n rays. origin, direction (n, 3) float64 (direction unit length for camera
    and secondary rays; shadow rays are unit too); t_max (n,) float64;
    slot (n,) int64: the wave radiance slot its light adds to; weight (n, 3): the
    colour its radiance is multiplied by before it reaches the film;
    path (n,) int64: an id unique to the ray's path from the camera, which seeds
    the jitter of everything sampled along it; leaves (n,) int32: the instance the
    ray left where it cannot meet it again, which the tracer skips
    (`intersect.instances_left`), -1 for none."""
    origin: np.ndarray
    direction: np.ndarray
    t_max: np.ndarray
    slot: np.ndarray
    weight: np.ndarray
    path: np.ndarray
    leaves: np.ndarray

    @property
    def size(self) -> int:
        return self.origin.shape[0]


def nothing_left(n: int) -> np.ndarray:
    """RayBatch.leaves of n rays that left no instance (camera rays)."""
    return np.full(n, -1, np.int32)


@dataclass(frozen=True)
class HitBatch:
    """Closest hits of n rays: t (n,) float64 (inf on a miss); inst (n,) int32
    (-1 on a miss); prim (n,) int32 (triangle of a mesh, face 0..5 of a box);
    b1, b2 (n,) float64 barycentrics of a triangle hit."""
    t: np.ndarray
    inst: np.ndarray
    prim: np.ndarray
    b1: np.ndarray
    b2: np.ndarray

    @staticmethod
    def empty(n: int) -> "HitBatch":
        return HitBatch(np.empty(n), np.empty(n, np.int32), np.empty(n, np.int32),
                        np.empty(n), np.empty(n))


@dataclass(frozen=True)
class SurfaceBatch:
    """Shading points of the rays that hit: ray (n,) int64 index into the ray
    batch; p (n, 3) world position; n (n, 3) unit shading normal facing the
    incoming ray; ng (n, 3) unit geometric normal, same side; wo (n, 3) unit
    direction back to the ray's origin; material (n,) int32; scale (n,) size of
    the rounding error bound to offset spawned rays by; entering (n,) bool: the
    ray arrives from the outside (decided with the geometric normal); inst (n,)
    int32: the instance hit (a CSG solid's own, not its operand's)."""
    ray: np.ndarray
    p: np.ndarray
    n: np.ndarray
    ng: np.ndarray
    wo: np.ndarray
    material: np.ndarray
    scale: np.ndarray
    entering: np.ndarray
    inst: np.ndarray

    @property
    def size(self) -> int:
        return self.p.shape[0]


def concatenate(batches: list[RayBatch]) -> RayBatch:
    """One wave from several (the reflected and refracted rays of a bounce)."""
    if len(batches) == 1:
        return batches[0]
    return RayBatch(*(np.concatenate([getattr(b, f) for b in batches])
                      for f in ("origin", "direction", "t_max", "slot", "weight", "path",
                                "leaves")))
