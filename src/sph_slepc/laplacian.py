"""Rows of minus the SPH Laplacian, Eqs. (1)-(2) (plain NumPy/SciPy, no MPI).

``(-L)_ab = -W_ab`` (a ≠ b) and ``(-L)_aa = Σ_{b≠a} W_ab`` with ``W_ab = -2 V w'(r_ab)/r_ab``
(Eq. (2)); the diagonal is computed as exactly minus the off-diagonal row sum, so ``-L 1 = 0``
to rounding and the constant vector is the null vector (Eq. (3)).  Under periodicity every
image within the support adds to ``W_ab``; images of a particle itself cancel in ``-L``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .kernels import Kernel
from .neighbours import pairs_within, periodic_images


@dataclass
class LocalRows:
    """Rows ``row_start .. row_start + n_rows - 1`` of the global N × N matrix, in CSR form with
    global, sorted column indices (the diagonal included)."""

    row_start: int
    n_global: int
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    @property
    def n_rows(self) -> int:
        return len(self.indptr) - 1

    @property
    def nnz(self) -> int:
        return len(self.data)

    def to_scipy(self) -> sp.csr_matrix:
        return sp.csr_matrix((self.data, self.indices, self.indptr), shape=(self.n_rows, self.n_global))


def pair_weights(kernel: Kernel, volume: float, r: np.ndarray) -> np.ndarray:
    """W_ab = -2 V w'(r_ab)/r_ab, Eq. (2)."""
    return -2.0 * volume * kernel.dw_over_r(r)


def assemble_rows(
    kernel: Kernel,
    volume: float,
    row_start: int,
    own_positions: np.ndarray,
    source_positions: np.ndarray,
    source_index: np.ndarray,
    n_global: int,
    box=None,
) -> LocalRows:
    """Rows of -L for the particles ``own_positions`` (global rows ``row_start ..``), with
    neighbours taken from ``source_positions`` (global indices ``source_index``; they must
    contain every particle within the support, the own ones included).  ``box`` makes the set
    periodic (positions inside ``[0, box)``)."""
    radius = kernel.support_radius
    n_rows = len(own_positions)
    src_x, src_i = periodic_images(source_positions, source_index, box, radius)
    sources = SourceTree(src_x, src_i, radius)
    indptr, indices, data = [np.zeros(1, dtype=np.int64)], [], []
    start, block = 0, 256  # the first block measures the pairs per row
    while start < n_rows:
        stop = min(n_rows, start + block)
        ptr, col, val = _block_rows(kernel, volume, row_start + start, own_positions[start:stop], sources, n_global)
        indptr.append(ptr[1:] + indptr[-1][-1])
        indices.append(col)
        data.append(val)
        per_row = max(1.0, len(val) / (stop - start))
        start, block = stop, max(16, int(BLOCK_PAIRS / per_row))
    return LocalRows(row_start, n_global, np.concatenate(indptr),
                     np.concatenate(indices) if indices else np.zeros(0, dtype=np.int64),
                     np.concatenate(data) if data else np.zeros(0))


#: Pairs handled at once: blocks of rows this size keep the temporaries in cache (a 10x
#: speed-up over whole-array evaluation measured here, where fresh pages are expensive).
BLOCK_PAIRS = 1 << 16


class SourceTree:
    """The k-d tree of the source particles (images included) with their global indices."""

    def __init__(self, positions: np.ndarray, index: np.ndarray, radius: float):
        self.tree, self.index, self.radius = cKDTree(positions), index, radius


def _block_rows(kernel, volume, first_row, targets, sources: SourceTree, n_global):
    """CSR (indptr, global sorted columns, values) of the rows ``first_row ..`` of -L."""
    n = len(targets)
    i, j, r = pairs_within(targets, sources.tree, sources.radius)
    col = sources.index[j]
    off = col != first_row + i  # a particle and its own images do not enter -L
    key = i[off] * n_global + col[off]
    value = -pair_weights(kernel, volume, r[off])
    order = np.argsort(key, kind="stable")
    key, value = key[order], value[order]
    # one entry per (a, b): images of one neighbour add up
    first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]]) if len(key) else np.zeros(0, dtype=np.int64)
    value = np.add.reduceat(value, first) if len(key) else value
    key = key[first]
    row = key // n_global
    diagonal = -np.bincount(row, weights=value, minlength=n)  # exactly minus the row sum
    rows = np.arange(n)
    key = np.concatenate([key, rows * n_global + first_row + rows])
    value = np.concatenate([value, diagonal])
    order = np.argsort(key, kind="stable")
    key, value = key[order], value[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(key // n_global, minlength=n), out=indptr[1:])
    return indptr, key % n_global, value
