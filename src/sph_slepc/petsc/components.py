"""Connected components of the neighbour graph of a distributed matrix.

Each rank labels the components of its local graph (own rows and the ghost columns they touch),
the owners' labels of the ghosts are fetched with one VecScatter, and the links between local
components are merged on every rank by union-find.  The dimension of the null space of -L is
the number of components (Eq. (3)).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from mpi4py import MPI
from petsc4py import PETSc
from scipy.sparse.csgraph import connected_components as _local_components


def _find(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


def connected_components(mat: PETSc.Mat) -> tuple[int, np.ndarray]:
    """(number of components, label 0..c-1 of each own row); labels are numbered by the
    smallest global row of each component, so they do not depend on the number of ranks."""
    comm = mat.getComm().tompi4py()
    start, end = mat.getOwnershipRange()
    n_own = end - start
    indptr, cols, _ = mat.getValuesCSR()
    cols = np.asarray(cols, dtype=np.int64)
    ghosts = np.unique(cols[(cols < start) | (cols >= end)])
    # local graph: nodes 0..n_own-1 are own rows, n_own.. are the ghosts
    local_col = np.where((cols >= start) & (cols < end), cols - start, 0)
    ghost_pos = np.searchsorted(ghosts, cols)
    is_ghost = (cols < start) | (cols >= end)
    local_col[is_ghost] = n_own + ghost_pos[is_ghost]
    rows = np.repeat(np.arange(n_own), np.diff(indptr))
    n_nodes = n_own + len(ghosts)
    graph = sp.csr_matrix((np.ones(len(cols)), (rows, local_col)), shape=(n_nodes, n_nodes))
    n_local, local_label = _local_components(graph, directed=False)

    # global id of a local component: the smallest global row in it, among own rows
    big = np.iinfo(np.int64).max
    global_rows = np.concatenate([np.arange(start, end), ghosts])
    smallest_own = np.full(n_local, big, dtype=np.int64)
    np.minimum.at(smallest_own, local_label[:n_own], global_rows[:n_own])
    own_root = smallest_own[local_label[:n_own]]  # per own row

    # fetch the owners' component ids of the ghosts
    vec = mat.createVecRight()
    vec.setArray(own_root.astype(float))  # exact for ids < 2^53
    ghost_vec = PETSc.Vec().createSeq(len(ghosts), comm=PETSc.COMM_SELF)
    index_set = PETSc.IS().createGeneral(ghosts.astype(PETSc.IntType), comm=PETSc.COMM_SELF)
    scatter = PETSc.Scatter().create(vec, index_set, ghost_vec, None)
    scatter.scatter(vec, ghost_vec, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
    ghost_root = ghost_vec.getArray().astype(np.int64)
    for obj in (scatter, index_set, ghost_vec, vec):
        obj.destroy()

    # links: a local component containing a ghost joins the ghost's owner component
    comp_of_ghost = local_label[n_own:]
    links = np.stack([smallest_own[comp_of_ghost], ghost_root], axis=1)
    links = links[links[:, 0] != big]  # ghost-only components cannot occur; guard anyway
    all_links = np.concatenate(comm.allgather(links)) if comm.size > 1 else links
    roots = np.unique(np.concatenate(comm.allgather(np.unique(own_root))))
    parent = np.arange(len(roots))
    pos = {int(r): i for i, r in enumerate(roots)}
    for a, b in np.unique(all_links, axis=0) if len(all_links) else []:
        ra, rb = _find(parent, pos[int(a)]), _find(parent, pos[int(b)])
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)  # roots are sorted: the smaller index wins
    final = np.array([_find(parent, i) for i in range(len(roots))])
    component_ids = np.unique(final)
    number = np.searchsorted(component_ids, final)  # 0..c-1, ordered by smallest row
    labels = number[np.searchsorted(roots, own_root)]
    return len(component_ids), labels
