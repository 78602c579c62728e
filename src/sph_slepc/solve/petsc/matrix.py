"""The distributed PETSc matrix of -L and the vectors of its null space."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ...operator.laplacian import LocalRows, rows_of_range
from ...particles import ownership_range


def create_matrix(rows: LocalRows, comm: MPI.Comm) -> PETSc.Mat:
    """AIJ matrix on ``comm`` that *uses* each rank's split CSR arrays (no copy:
    ``MatCreateMPIAIJWithSplitArrays``, or ``MatCreateSeqAIJWithArrays`` on one rank).  The
    arrays stay owned by the returned Mat; PETSc renumbers ``rows.off_indices`` in place."""
    if PETSc.IntType != rows.diag_indices.dtype:
        raise OverflowError(f"PETSc's integers are {np.dtype(PETSc.IntType)}, the rows' {rows.diag_indices.dtype}")
    n_local, n_global = rows.n_rows, rows.n_global
    size = ((n_local, n_global), (n_local, n_global))
    diag = (rows.diag_indptr, rows.diag_indices, rows.diag_data)
    if comm.size == 1:
        mat = PETSc.Mat().createAIJWithArrays(size, diag, comm=comm)
    else:
        off = (rows.off_indptr, rows.off_indices, rows.off_data)
        mat = PETSc.Mat().createAIJWithArrays(size, (diag, off), comm=comm)
    rows.handed_to_petsc = True
    mat.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    mat.assemble()
    start, end = mat.getOwnershipRange()
    if (start, end) != (rows.row_start, rows.row_start + n_local):
        raise RuntimeError(f"row ownership {start}..{end} differs from the assembled rows")
    return mat


def constant_vector(mat: PETSc.Mat, weights: np.ndarray | None = None) -> PETSc.Vec:
    """The unit null vector of a connected set (Eq. (3)): 1/sqrt(N), or ``weights`` (V_a^½ of
    the own rows, for the symmetrised matrix of per-particle volumes) normalised."""
    vec = mat.createVecRight()
    if weights is None:
        vec.set(1.0 / np.sqrt(mat.getSize()[0]))
    else:
        vec.setArray(weights)
        vec.normalize()
    return vec


def indicator_vectors(mat: PETSc.Mat, labels: np.ndarray, n_components: int,
                      weights: np.ndarray | None = None) -> list[PETSc.Vec]:
    """Unit (weighted) indicator vectors of the connected components (``labels`` of the own rows,
    ``0 .. n_components - 1``): an orthonormal basis of the null space of -L (or of S)."""
    comm = mat.getComm().tompi4py()
    w = np.ones(len(labels)) if weights is None else np.asarray(weights, dtype=float)
    norms = np.sqrt(comm.allreduce(np.bincount(labels, weights=w * w, minlength=n_components), op=MPI.SUM))
    # a component with no row here (all its particles removed: a splash on a Dirichlet surface) has
    # norm 0 and a zero vector, which the caller drops
    scale = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0.0)
    vectors = []
    for c in range(n_components):
        vec = mat.createVecRight()
        vec.setArray(np.where(labels == c, w * scale[c], 0.0))
        vectors.append(vec)
    return vectors


def gather_dense(mat: PETSc.Mat, root: int = 0) -> np.ndarray | None:
    """The whole matrix as a dense array on ``root`` (None elsewhere); for small N only."""
    comm = mat.getComm().tompi4py()
    indptr, indices, data = mat.getValuesCSR()
    start, _ = mat.getOwnershipRange()
    parts = comm.gather((start, indptr, indices, data), root=root)
    if comm.rank != root:
        return None
    n = mat.getSize()[0]
    dense = np.zeros((n, n))
    for start, indptr, indices, data in parts:
        rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr)) + start
        dense[rows, indices] = data
    return dense


def assemble_matrix(particles, kernel, comm: MPI.Comm) -> tuple[PETSc.Mat, LocalRows]:
    """-L (Eqs. (1)-(2)) of a particle set as an AIJ matrix on ``comm`` that uses the rows'
    arrays (no copy): each rank builds the rows of its own index block."""
    start, end = ownership_range(particles.n_particles, comm.rank, comm.size)
    rows = rows_of_range(particles, kernel, start, end)
    return create_matrix(rows, comm), rows


def reduced_matrix(mat: PETSc.Mat, removed: np.ndarray, labels: np.ndarray, n_components: int,
             weights: np.ndarray | None = None):
    """-L without the rows and columns of the ``removed`` particles (mask of the own rows): the
    paper's pinned pressure (particle 0), or p = 0 on the free surface (Dirichlet).  Returns the
    reduced matrix and the indicators of the components that lose no particle (still null
    vectors of it); the others are gone (every eigenvalue of such a component is positive)."""
    comm = mat.getComm().tompi4py()
    start, _ = mat.getOwnershipRange()
    keep = np.flatnonzero(~removed)
    index_set = PETSc.IS().createGeneral((start + keep).astype(PETSc.IntType), comm=mat.getComm())
    sub = mat.createSubMatrix(index_set, index_set)
    index_set.destroy()
    touched = np.zeros(n_components, dtype=bool)
    touched[np.unique(labels[removed])] = True
    comm.Allreduce(MPI.IN_PLACE, touched, op=MPI.LOR)
    vectors = indicator_vectors(sub, labels[keep], n_components, None if weights is None else weights[keep])
    for c in np.flatnonzero(touched):
        vectors[c].destroy()
    return sub, [vectors[c] for c in np.flatnonzero(~touched)]
