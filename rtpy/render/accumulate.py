"""accumulate: add each ray's weighted radiance to its slot of the wave buffer.

Two rays of one bounce may share a slot (the reflected and refracted children of
one hit), so this is a serial loop rather than a prange: no two threads may add
to the same slot, and np.add.at does the same work about 20 times slower.
"""
from ..jit import scalar


@scalar
def accumulate(radiance, slot, index, weight, colour):
    """radiance[slot[index[k]]] += weight[index[k]] · colour[k] for every k."""
    for k in range(index.shape[0]):
        r = index[k]
        s = slot[r]
        for c in range(3):
            radiance[s, c] += weight[r, c] * colour[k, c]
