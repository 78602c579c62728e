"""Rows of minus the SPH Laplacian, Eqs. (1)-(2), in bounded blocks (plain NumPy/SciPy, no MPI).

Uniform volume V: ``(-L)_ab = -W_ab`` (a ≠ b) and ``(-L)_aa = Σ_{b≠a} W_ab`` with
``W_ab = -2 V w'(r_ab)/r_ab`` (Eq. (2)); the diagonal is computed as exactly minus the
off-diagonal row sum, so ``-L 1 = 0`` to rounding and the constant vector is the null vector
(Eq. (3)).

Per-particle volumes V_b: Eq. (1) without the constant-volume assumption is ``-L = D - G V`` with
``G_ab = -2 w'(r_ab)/r_ab``, ``V = diag(V_b)``, ``D_a = Σ_b G_ab V_b``.  It is not symmetric, but
``V^½ (-L) V^-½ = S = D - V^½ G V^½`` is, with the same eigenvalues; the rows built here are
those of S (``S_ab = -sqrt(V_a V_b) G_ab``), whose null vector is ``V^½ 1`` instead of ``1``.

Under periodicity every image within the support adds to ``G_ab``; images of a particle itself
cancel in ``-L``.  Rows are produced a block at a time (about ``BLOCK_PAIRS`` pairs) and written
straight into the rank's final arrays, in PETSc's split MPIAIJ layout: the *diagonal block*
(columns owned by the rank, local numbering) and the *off-diagonal block* (other columns, global
numbering).  No array of all pairs, COO triplets or a second CSR copy is ever held.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..kernels import Kernel
from .neighbours import SourceTree, stable_argsort
from .walls import image_walls

#: Integer type of the CSR arrays (PETSc's default 32-bit PetscInt).
INDEX_DTYPE = np.int32

#: Pairs handled at once: blocks of rows this size keep the temporaries in cache (a 10x
#: speed-up over whole-array evaluation measured here, where fresh pages are expensive; 2^15
#: was 1.13x faster than 2^16 at 3-D N = 216 000 on 2 ranks, 2^14 no faster: docs/solvers.md).
BLOCK_PAIRS = 1 << 15


@dataclass
class LocalRows:
    """Rows ``row_start .. row_start + n_rows - 1`` of the global N × N matrix in split CSR form.

    ``diag_*``: columns ``row_start .. row_start + n_rows - 1`` (the rank's own, numbered from 0,
    the diagonal included); ``off_*``: every other column, global numbering.  Column indices are
    sorted within each row.  ``create_matrix`` hands these arrays to PETSc without a copy, after
    which PETSc renumbers ``off_indices`` (``handed_to_petsc`` is then set)."""

    row_start: int
    n_global: int
    diag_indptr: np.ndarray
    diag_indices: np.ndarray
    diag_data: np.ndarray
    off_indptr: np.ndarray
    off_indices: np.ndarray
    off_data: np.ndarray
    null_weights: np.ndarray | None = None  # V_a^½ of the own rows (per-particle volumes), else None
    handed_to_petsc: bool = False
    truncated: "LocalRows | None" = None  # the rows of P_ρ (``assemble_rows``' ``truncation_radius``)
    diagonal_values: np.ndarray | None = None  # the diagonal as the assembly wrote it, else None

    @property
    def n_rows(self) -> int:
        return len(self.diag_indptr) - 1

    @property
    def nnz(self) -> int:
        return int(self.diag_indptr[-1]) + int(self.off_indptr[-1])

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.diag_indptr, self.diag_indices, self.diag_data,
                                      self.off_indptr, self.off_indices, self.off_data))

    def diagonal(self) -> np.ndarray:
        """The diagonal entries of the own rows: as the assembly wrote them, or found in the
        diagonal block (a pass over every non-zero with a row index each: 24 s and 1.2 GB a rank
        at 2-D N = 10⁷, where the stored copy costs 8 bytes a row)."""
        if self.diagonal_values is not None:
            return self.diagonal_values
        own = np.repeat(np.arange(self.n_rows, dtype=self.diag_indices.dtype), np.diff(self.diag_indptr))
        on_diagonal = self.diag_indices == own
        out = np.zeros(self.n_rows)
        out[own[on_diagonal]] = self.diag_data[on_diagonal]
        return out

    def strong_part(self, threshold: float) -> "LocalRows":
        """The rows with only the diagonal and the entries with |S_ab| ≥ ``threshold`` (a copy):
        the graph of the strong links, whose components inside a component of the whole graph
        are the groups that hang on by weak links only (``pipeline._nearly_detached``).  Its
        transient is about 9 bytes an entry (a mask, a count) beside the 12 of the copy kept."""
        def keep(indptr, indices, data, own_diagonal):
            mask = np.abs(data) >= threshold
            if own_diagonal:
                row = np.repeat(np.arange(self.n_rows, dtype=indices.dtype), np.diff(indptr))
                mask |= indices == row
            kept_before = np.zeros(len(mask) + 1, dtype=np.int64 if len(mask) >= 2**31 else INDEX_DTYPE)
            np.cumsum(mask, out=kept_before[1:])  # entries kept before each entry
            return kept_before[indptr].astype(INDEX_DTYPE), indices[mask], data[mask]

        diag = keep(self.diag_indptr, self.diag_indices, self.diag_data, True)
        off = keep(self.off_indptr, self.off_indices, self.off_data, False)
        return LocalRows(self.row_start, self.n_global, *diag, *off, null_weights=self.null_weights)

    @classmethod
    def from_scipy(cls, rows: sp.csr_matrix, row_start: int, null_weights=None) -> "LocalRows":
        """The split form of ``rows`` (own rows × global columns, as ``to_scipy`` gives them)."""
        rows = sp.csr_matrix(rows)
        rows.sort_indices()
        n_rows, n_global = rows.shape
        row = np.repeat(np.arange(n_rows), np.diff(rows.indptr))
        local = (rows.indices >= row_start) & (rows.indices < row_start + n_rows)
        parts = _split(row, rows.indices.astype(np.int64), rows.data, local, n_rows, row_start)
        d_cnt, d_col, d_val, o_cnt, o_col, o_val = parts
        ptr = lambda counts: np.r_[0, np.cumsum(counts)].astype(INDEX_DTYPE)  # noqa: E731
        return cls(row_start, n_global, ptr(d_cnt), d_col, np.ascontiguousarray(d_val), ptr(o_cnt), o_col,
                   np.ascontiguousarray(o_val), null_weights=null_weights)

    def to_scipy(self) -> sp.csr_matrix:
        """The rows as one SciPy CSR matrix with global columns (for tests and small N)."""
        if self.handed_to_petsc:
            raise RuntimeError("the off-diagonal columns now belong to PETSc (renumbered)")
        diag = sp.csr_matrix((self.diag_data, self.diag_indices + self.row_start, self.diag_indptr),
                             shape=(self.n_rows, self.n_global))
        off = sp.csr_matrix((self.off_data, self.off_indices, self.off_indptr),
                            shape=(self.n_rows, self.n_global))
        out = (diag + off).tocsr()
        out.sort_indices()
        return out


def pair_weights(kernel: Kernel, volume: float, r: np.ndarray) -> np.ndarray:
    """W_ab = -2 V w'(r_ab)/r_ab, Eq. (2)."""
    return -2.0 * volume * kernel.dw_over_r(r)


class _Growing:
    """A 1-D array filled block by block and trimmed to its length at the end (``realloc``).
    Room is reserved with ``np.empty``, whose pages cost no memory until they are written, and
    grown by a fresh array and one copy of the filled part: ``ndarray.resize`` zero-fills what
    it adds, and growing the rows' arrays with it cost three times their size in resident
    memory at 2-D N = 10⁶ (measured: 0.51 GiB a rank for 0.16 GiB of growth)."""

    def __init__(self, dtype, capacity: int = 0):
        self.array, self.length = np.empty(max(capacity, 1), dtype=dtype), 0

    def reserve(self, capacity: int) -> None:
        if capacity > len(self.array):
            grown = np.empty(capacity, dtype=self.array.dtype)
            grown[:self.length] = self.array[:self.length]
            self.array = grown

    def extend(self, values: np.ndarray) -> None:
        need = self.length + len(values)
        if need > len(self.array):
            self.reserve(max(need, int(1.25 * len(self.array)) + 4096))
        self.array[self.length:need] = values
        self.length = need

    def final(self) -> np.ndarray:
        self.array.resize(self.length, refcheck=False)
        return self.array


def assemble_rows(
    kernel: Kernel,
    volume: float,
    row_start: int,
    own_positions: np.ndarray,
    source_positions: np.ndarray,
    source_index: np.ndarray,
    n_global: int,
    box=None,
    own_volumes: np.ndarray | None = None,
    source_volumes: np.ndarray | None = None,
    truncation_radius: float | None = None,
    walls=None,
) -> LocalRows:
    """Rows of -L (uniform ``volume``), or of its symmetrised form S when ``own_volumes`` and
    ``source_volumes`` are given, for the particles ``own_positions`` (global rows
    ``row_start ..``), with neighbours taken from ``source_positions`` (global indices
    ``source_index``; they must contain every particle within the support, the own ones
    included).  ``box`` makes the set periodic (positions inside ``[0, box)``); ``walls`` (mirror,
    ``operator/walls.py``) adds the sources' mirror images, each in its source's column.

    With ``truncation_radius`` ρ, the same pass also builds the rows of P_ρ (``.truncated``): the
    pairs with r_ab < ρ only and the diagonal of those alone, Eq. (2) with the kernel cut at ρ, so
    that P_ρ has -L's null vector and 0 ≤ P_ρ ≤ -L (-L - P_ρ is the operator of the pairs beyond ρ,
    a weighted graph Laplacian: positive semi-definite).  It is the multigrid's matrix for λ_min
    (docs/solvers.md)."""
    n_rows = len(own_positions)
    if n_global > np.iinfo(INDEX_DTYPE).max:
        raise OverflowError(f"N = {n_global} needs a PETSc built with 64-bit indices")
    per_particle = own_volumes is not None
    tree = SourceTree(source_positions, source_index, kernel.support_radius, box, walls)
    own_index = row_start + np.arange(n_rows)
    if n_rows and not np.array_equal(tree.sorted_index[np.minimum(tree.rank_of(own_index), tree.n_sources - 1)],
                                     own_index):
        raise ValueError("the sources must contain the own particles (rows row_start ..)")
    src_vol = None if not per_particle else np.asarray(source_volumes, dtype=float)
    null_weights = None if not per_particle else np.sqrt(np.asarray(own_volumes, dtype=float))
    mean_volume = volume if not per_particle else (float(np.mean(own_volumes)) if n_rows else 1.0)
    radii = [kernel.support_radius] + ([] if truncation_radius is None else [truncation_radius])
    outputs = [_SplitRows(n_rows, expected_pairs(own_positions.shape[1], r, mean_volume)) for r in radii]
    own_end = row_start + n_rows
    start, block = 0, 256  # the first block measures the pairs per row
    while start < n_rows:
        stop = min(n_rows, start + block)
        vols = None if not per_particle else (np.asarray(own_volumes[start:stop], dtype=float), src_vol)
        parts = _block_rows(kernel, volume, row_start + start, own_positions[start:stop], tree,
                            row_start, own_end, vols, truncation_radius)
        for out, part in zip(outputs, parts):
            out.add(start, stop, part)
        per_row = max(1.0, (len(parts[0][2]) + len(parts[0][5])) / (stop - start))
        start, block = stop, max(16, int(BLOCK_PAIRS / per_row))
    rows = outputs[0].final(row_start, n_global, null_weights)
    if truncation_radius is not None:
        rows.truncated = outputs[1].final(row_start, n_global, null_weights)
    return rows


def expected_pairs(dim: int, radius: float, volume: float) -> float:
    """Non-zeros a row of a set of number density 1/V: the particles within ``radius``,
    |B_radius| / V, and the diagonal."""
    return math.pi ** (dim / 2) / math.gamma(dim / 2 + 1) * radius**dim / volume + 1.0


class _SplitRows:
    """The split CSR arrays of ``assemble_rows``, filled a block of rows at a time; room for
    ``expected`` non-zeros a row (``expected_pairs``) or the first block's density if more."""

    def __init__(self, n_rows: int, expected: float = 0.0):
        self.expected = expected
        self.diag_ptr = np.zeros(n_rows + 1, dtype=np.int64)
        self.off_ptr = np.zeros(n_rows + 1, dtype=np.int64)
        self.diag_j, self.diag_v = _Growing(INDEX_DTYPE), _Growing(np.float64)
        self.off_j, self.off_v = _Growing(INDEX_DTYPE), _Growing(np.float64)
        self.diagonal = np.empty(n_rows)

    def add(self, start: int, stop: int, part) -> None:
        d_cnt, d_col, d_val, o_cnt, o_col, o_val, diagonal = part
        self.diagonal[start:stop] = diagonal
        if start == 0:  # room for the whole rank, in both blocks: the first rows may lie on the
            # rank's edge (most of their pairs off the rank) or on a free surface's corner (an
            # eighth of the pairs in 3-D: the arrays grew by copies, 1.7 × the peak of a periodic
            # set's assembly), so at least the set's density; room never written costs no memory
            first = (len(d_col) + len(o_col)) / (stop - start)
            room = int(1.1 * (len(self.diag_ptr) - 1) * max(first, self.expected)) + 4096
            for array in (self.diag_j, self.diag_v, self.off_j, self.off_v):
                array.reserve(room)
        self.diag_ptr[start + 1:stop + 1] = d_cnt
        self.off_ptr[start + 1:stop + 1] = o_cnt
        self.diag_j.extend(d_col), self.diag_v.extend(d_val)
        self.off_j.extend(o_col), self.off_v.extend(o_val)

    def final(self, row_start: int, n_global: int, null_weights) -> LocalRows:
        np.cumsum(self.diag_ptr, out=self.diag_ptr)
        np.cumsum(self.off_ptr, out=self.off_ptr)
        if max(self.diag_ptr[-1], self.off_ptr[-1]) > np.iinfo(INDEX_DTYPE).max:
            raise OverflowError(f"{self.diag_ptr[-1] + self.off_ptr[-1]} non-zeros on one rank: use more ranks")
        return LocalRows(
            row_start, n_global,
            self.diag_ptr.astype(INDEX_DTYPE), self.diag_j.final(), self.diag_v.final(),
            self.off_ptr.astype(INDEX_DTYPE), self.off_j.final(), self.off_v.final(),
            null_weights=null_weights, diagonal_values=self.diagonal,
        )


def _block_rows(kernel, volume, first_row, targets, tree: SourceTree, own_start, own_end, vols,
                truncation_radius=None):
    """Rows ``first_row ..`` of -L (or S) split into the diagonal block (per-row counts, local
    columns, values; the diagonal entry included) and the off-diagonal block (counts, global
    columns, values), columns sorted within each row, and the rows' diagonal entries; a list of
    that one split, and with ``truncation_radius`` the split of P_ρ's rows after it."""
    n = len(targets)
    i, j, r = tree.pairs_within(targets)
    col = tree.index[j]
    # every row has its pair with itself (r = 0: the sources hold the own particles), which is
    # the diagonal entry's place; it and the particle's own images do not enter -L (G_aa = 0)
    g = -2.0 * kernel.dw_over_r(r)  # G_ab
    g[col == first_row + i] = 0.0
    inside = None if truncation_radius is None else r < truncation_radius
    if vols is None:
        value = g * -volume
    else:
        own_v, src_v = vols
        vb = src_v[tree.source[j]]
        diagonal = np.bincount(i, weights=g * vb, minlength=n)  # D_a = Σ_b G_ab V_b
        if inside is not None:
            diagonal_inside = np.bincount(i, weights=np.where(inside, g * vb, 0.0), minlength=n)
        value = -np.sqrt(own_v[i] * vb) * g
    # sort by (row, column): the key spans the block's own columns only (a compact block's
    # neighbours are a narrow band of ranks), so it stays below 2³² and takes two radix passes
    # whatever N (the sources' whole range took three from about 3 · 10⁶ sources a rank)
    column = tree.column_rank[j]
    lowest = int(column.min()) if len(column) else 0
    span = int(column.max()) - lowest + 1 if len(column) else 1
    key = i * span + (column - lowest)
    order = stable_argsort(key, n * span)
    row, col, value = np.repeat(np.arange(n), np.bincount(i, minlength=n)), col[order], value[order]
    value_inside = None  # P_ρ's values where images of one neighbour lie on both sides of ρ
    if inside is not None:
        inside = inside[order]
    if tree.repeats:  # one entry per (a, b): images of one neighbour add up
        key = key[order]
        first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        if inside is not None:
            value_inside = np.add.reduceat(np.where(inside, value, 0.0), first)
            inside = np.logical_or.reduceat(inside, first)
        row, col, value = row[first], col[first], np.add.reduceat(value, first)
    on_diagonal = col == first_row + row
    if vols is None:
        diagonal = -np.bincount(row, weights=value, minlength=n)  # exactly minus the row sum
    value[on_diagonal] = diagonal
    local = (col >= own_start) & (col < own_end)
    splits = [_split(row, col, value, local, n, own_start) + (value[on_diagonal],)]
    if inside is not None:  # P_ρ: the entries within ρ and the diagonal, which is their own
        kept = np.flatnonzero(inside | on_diagonal)
        row, col, local, on_diagonal = row[kept], col[kept], local[kept], on_diagonal[kept]
        value = (value if value_inside is None else value_inside)[kept]
        if vols is None:
            off = ~on_diagonal
            diagonal_inside = -np.bincount(row[off], weights=value[off], minlength=n)
        value[on_diagonal] = diagonal_inside
        splits.append(_split(row, col, value, local, n, own_start) + (value[on_diagonal],))
    return splits


def _split(row, col, value, local, n, own_start):
    # index arrays, not boolean masks: NumPy's masked copy is several times slower on a mask
    # without long runs (P_ρ's entries, a rank's edge)
    on, off = np.flatnonzero(local), np.flatnonzero(~local)
    return (np.bincount(row[on], minlength=n), (col[on] - own_start).astype(INDEX_DTYPE), value[on],
            np.bincount(row[off], minlength=n), col[off].astype(INDEX_DTYPE), value[off])


def rows_of_range(particles, kernel: Kernel, start: int, end: int,
                  truncation_radius: float | None = None) -> LocalRows:
    """The rows ``start .. end-1`` of -L (Eqs. (1)-(2)) of a particle set, from those particles
    and their halo (``particles.neighbour_candidates``: a mirror image is never nearer than its
    source) and the set's walls; with per-particle volumes the rows of the symmetrised S; with ``truncation_radius`` ρ, those of P_ρ as well (``rows.truncated``)."""
    candidates = particles.neighbour_candidates(start, end, kernel.support_radius)
    uniform = particles.uniform_volume
    volumes = {} if uniform is not None else {
        "own_volumes": particles.volumes(np.arange(start, end)),
        "source_volumes": particles.volumes(candidates),
    }
    source_positions = particles.positions(candidates)
    # the candidates are sorted and hold the own particles: their positions are a slice of the
    # sources' (one call of ``positions`` fewer: 1.7 s a rank at 2-D N = 10⁷ with jitter)
    first = int(np.searchsorted(candidates, start))
    if first + end - start <= len(candidates) and np.array_equal(candidates[first:first + end - start],
                                                                  np.arange(start, end)):
        own_positions = source_positions[first:first + end - start]
    else:
        own_positions = particles.positions(np.arange(start, end))
    return assemble_rows(
        kernel, uniform, start, own_positions, source_positions, candidates, particles.n_particles,
        particles.box, **volumes, truncation_radius=truncation_radius, walls=image_walls(particles.walls),
    )


def smallest_kept_diagonal(rows: LocalRows) -> float:
    """min_a (P_ρ)_aa / (-L)_aa over the own rows with a neighbour (1 with none): the share of
    each particle's coupling that P_ρ keeps."""
    full, truncated = rows.diagonal(), rows.truncated.diagonal()
    coupled = full > 0.0
    return float(np.min(truncated[coupled] / full[coupled])) if coupled.any() else 1.0
