"""The distributed PETSc matrix of -L and the vectors of its null space."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ..laplacian import LocalRows


def create_matrix(rows: LocalRows, comm: MPI.Comm) -> PETSc.Mat:
    """MPI AIJ matrix from each rank's own rows, exactly preallocated from the CSR arrays."""
    n_local, n_global = rows.n_rows, rows.n_global
    int_type = PETSc.IntType
    if n_global > np.iinfo(int_type).max:
        raise OverflowError(f"N = {n_global} needs a PETSc built with 64-bit indices")
    mat = PETSc.Mat().createAIJ(
        size=((n_local, n_global), (n_local, n_global)),
        csr=(rows.indptr.astype(int_type), rows.indices.astype(int_type), rows.data),
        comm=comm,
    )
    mat.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    mat.assemble()
    start, end = mat.getOwnershipRange()
    if (start, end) != (rows.row_start, rows.row_start + n_local):
        raise RuntimeError(f"row ownership {start}..{end} differs from the assembled rows")
    return mat


def constant_vector(mat: PETSc.Mat) -> PETSc.Vec:
    """The unit constant vector 1/sqrt(N), the null vector of -L (Eq. (3))."""
    vec = mat.createVecRight()
    vec.set(1.0 / np.sqrt(mat.getSize()[0]))
    return vec


def indicator_vectors(mat: PETSc.Mat, labels: np.ndarray, n_components: int) -> list[PETSc.Vec]:
    """Unit indicator vectors of the connected components (``labels`` of the own rows,
    ``0 .. n_components - 1``): an orthonormal basis of the null space of -L."""
    comm = mat.getComm().tompi4py()
    counts = comm.allreduce(np.bincount(labels, minlength=n_components), op=MPI.SUM)
    vectors = []
    for c in range(n_components):
        vec = mat.createVecRight()
        vec.setArray(np.where(labels == c, 1.0 / np.sqrt(counts[c]), 0.0))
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
