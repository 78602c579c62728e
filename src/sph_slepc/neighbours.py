"""All neighbour search: periodic images, the k-d tree of the sources, the pairs (plain
NumPy/SciPy, no MPI)."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree


def periodic_images(positions: np.ndarray, index: np.ndarray, box, radius: float):
    """Pad ``positions`` (inside ``[0, box)``) with every periodic image within ``radius`` of the
    box, axis by axis (corners come from the earlier axes' copies).  Layers of images are added
    until ``radius`` is covered, so a support larger than half the box, or than the box, gets
    every image.  Returns the padded positions and the global index of each copy."""
    if box is None:
        return positions, index
    x, idx = positions, index
    for axis, length in enumerate(np.asarray(box, dtype=float)):
        layers = int(math.ceil(radius / length))
        parts_x, parts_i = [x], [idx]
        for m in range(1, layers + 1):
            for sign in (1.0, -1.0):
                shifted = x[:, axis] + sign * m * length
                keep = (shifted > -radius) & (shifted < length + radius)
                if np.any(keep):
                    copy = x[keep].copy()
                    copy[:, axis] = shifted[keep]
                    parts_x.append(copy)
                    parts_i.append(idx[keep])
        x, idx = np.concatenate(parts_x), np.concatenate(parts_i)
    return x, idx


class SourceTree:
    """The k-d tree of the source particles, periodic images included, with the global index
    (and position in the source arrays) of every copy.

    ``repeats`` is true when one particle can lie within ``radius`` of a target through two
    images (some box side shorter than 2 · radius): only then must the pairs of one (a, b) be
    summed."""

    def __init__(self, positions: np.ndarray, index: np.ndarray, radius: float, box=None):
        source = np.arange(len(index), dtype=np.int64)
        x, self.source = periodic_images(positions, source, box, radius)
        self.index = np.asarray(index, dtype=np.int64)[self.source]
        self.tree, self.radius = cKDTree(x), radius
        self.repeats = box is not None and bool(np.min(np.asarray(box, dtype=float)) < 2.0 * radius)


def pairs_within(targets: np.ndarray, sources, radius: float):
    """All pairs (i, j, |t_i - s_j|) with distance < ``radius``: target rows i, source rows j
    (``sources``: positions, or their cKDTree)."""
    tree_t = cKDTree(targets)
    tree_s = sources if isinstance(sources, cKDTree) else cKDTree(sources)
    coo = tree_t.sparse_distance_matrix(tree_s, radius, output_type="ndarray")
    i = coo["i"].astype(np.int64)
    j = coo["j"].astype(np.int64)
    r = coo["v"]
    inside = r < radius
    return i[inside], j[inside], r[inside]
