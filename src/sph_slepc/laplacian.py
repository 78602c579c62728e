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
    i, j, r = pairs_within(own_positions, src_x, radius)
    col = src_i[j]
    off = col != row_start + i  # a particle and its own images do not enter -L
    i, col, w = i[off], col[off], pair_weights(kernel, volume, r[off])
    # Sum duplicate (a, b) pairs (several images), sort the columns.
    offdiag = sp.csr_matrix((-w, (i, col)), shape=(n_rows, n_global))
    offdiag.sum_duplicates()
    diagonal = -np.asarray(offdiag.sum(axis=1)).ravel()
    rows = np.arange(n_rows)
    full = offdiag + sp.csr_matrix((diagonal, (rows, rows + row_start)), shape=(n_rows, n_global))
    full.sort_indices()
    return LocalRows(row_start, n_global, full.indptr.astype(np.int64), full.indices.astype(np.int64), full.data)
