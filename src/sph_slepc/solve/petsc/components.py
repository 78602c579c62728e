"""Connected components of the neighbour graph, from each rank's split CSR rows.

Each rank labels the components of its diagonal block (own rows, own columns) with SciPy (as the
strong components of the symmetric graph: no transposed copy), the
owners' labels of the ghost columns are fetched with one VecScatter, and the links between
components are merged, on every rank alike, as a small graph of components.  The dimension of
the null space of -L is the number of components (Eq. (3)).  It runs on the rows before PETSc
takes them (``create_matrix`` renumbers the off-diagonal columns) and copies none of them.
``weakest_groups`` finds, on the same rows, the groups of particles that hang on by weak links
only (a droplet, a splash: docs/solvers.md §7).
(A pair at a distance within rounding of the support radius may appear in one row only; its
weight is then w'(R) ≈ 0, and the two sides it would join are numerically apart anyway.)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from mpi4py import MPI
from petsc4py import PETSc
from scipy.sparse.csgraph import connected_components as _components

from ...operator.laplacian import LocalRows


def connected_components(rows: LocalRows, comm: MPI.Comm) -> tuple[int, np.ndarray]:
    """(number of components, label 0..c-1 of each own row); labels are numbered by the
    smallest global row of each component, so they do not depend on the number of ranks."""
    if rows.handed_to_petsc:
        raise RuntimeError("connected_components needs the rows before create_matrix")
    start, n_own = rows.row_start, rows.n_rows
    graph = sp.csr_matrix((rows.diag_data, rows.diag_indices, rows.diag_indptr), shape=(n_own, n_own),
                          copy=False)
    # the graph is symmetric, so its strong components are its components; SciPy finds them
    # without the transposed copy that directed=False makes (3-D N = 10⁶: 9 s and a copy of
    # the rows, against 10× less time and none)
    n_local, local_label = _components(graph, directed=True, connection="strong")
    # the name of a local component: its smallest global row (rows are numbered in order)
    first = np.full(n_local, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(first, local_label, np.arange(start, start + n_own, dtype=np.int64))
    own_root = first[local_label]

    # the distinct (local component, ghost column) pairs, as one int64 key each: a sort of the
    # off-diagonal entries, then work on the distinct pairs only (3-D N = 216 000: 0.2 s against
    # 1.1 s for the ghosts' inverse and a row-wise unique of every entry's link)
    entry_row = np.repeat(np.arange(n_own), np.diff(rows.off_indptr))
    pair = np.unique(local_label[entry_row].astype(np.int64) * rows.n_global + rows.off_indices)
    pair_label, pair_ghost = np.divmod(pair, rows.n_global)
    ghosts = np.unique(pair_ghost)
    ghost_root = _owner_values(comm, start, n_own, rows.n_global, own_root, ghosts).astype(np.int64)
    # the distinct links between named components (few: what every rank gathers)
    link = np.unique(first[pair_label] * rows.n_global + ghost_root[np.searchsorted(ghosts, pair_ghost)])
    links = np.stack(np.divmod(link, rows.n_global), axis=1)

    all_links = np.concatenate(comm.allgather(links)) if comm.size > 1 else links
    roots = np.unique(np.concatenate(comm.allgather(first)) if comm.size > 1 else first)
    a, b = np.searchsorted(roots, all_links[:, 0]), np.searchsorted(roots, all_links[:, 1])
    merge = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(len(roots), len(roots))).tocsr()
    n_components, root_label = _components(merge, directed=False)
    # number the components by their smallest row (roots are sorted, so: first appearance)
    _, first_seen = np.unique(root_label, return_index=True)
    renumber = np.empty(n_components, dtype=np.int64)
    renumber[root_label[np.sort(first_seen)]] = np.arange(n_components)
    return int(n_components), renumber[root_label[np.searchsorted(roots, own_root)]]


def _owner_values(comm, start, n_own, n_global, values, ghosts) -> np.ndarray:
    """``values`` (one per own row, or a row of k per own row: floats, or integers < 2^53) of the
    rows ``ghosts`` from their owners, as floats (one scatter of blocks of k)."""
    values = np.asarray(values, dtype=float)
    k = 1 if values.ndim == 1 else values.shape[1]
    vec = PETSc.Vec().createMPI((n_own * k, n_global * k), bsize=k, comm=comm)
    vec.setArray(np.ascontiguousarray(values).ravel())
    ghost_vec = PETSc.Vec().createSeq(len(ghosts) * k, bsize=k, comm=PETSc.COMM_SELF)
    index_set = PETSc.IS().createBlock(k, ghosts.astype(PETSc.IntType), comm=PETSc.COMM_SELF)
    scatter = PETSc.Scatter().create(vec, index_set, ghost_vec, None)
    scatter.scatter(vec, ghost_vec, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
    out = ghost_vec.getArray().copy()
    for obj in (scatter, index_set, ghost_vec, vec):
        obj.destroy()
    return out if values.ndim == 1 else out.reshape(len(ghosts), k)


def weakest_groups(rows: LocalRows, labels: np.ndarray, n_components: int, strong_labels: np.ndarray,
                   n_strong: int, threshold: float, comm: MPI.Comm, count: int, levels: int = 13) -> list:
    """Up to ``count`` groups of particles with the smallest Rayleigh quotients
    q_G = cut_G / (V_G (1 − V_G/V_c)) of their indicators with the null space removed
    (cut_G = −Σ_{a∈G, b∉G} u_a S_ab u_b, V_G = Σ_{a∈G} u_a², u = V^½ from ``rows.null_weights``, or
    1; docs/solvers.md §7): the groups that hang on by links weaker than τ, for τ = ``threshold``
    and each of ``levels`` decades below it, that are less than half of their component.  Only
    the weak entries (|S_ab| < ``threshold``) can join two strong groups: they make a small graph
    of groups, gathered on every rank, on which the lower levels are found.  Each group is
    (the array of its ``strong_labels``: the components of ``rows.strong_part(threshold)``; the
    largest |S_ab| of its links to the rest), the smallest q_G first."""
    if rows.handed_to_petsc:
        raise RuntimeError("weakest_groups needs the rows before create_matrix")
    start, n_own = rows.row_start, rows.n_rows
    u = np.ones(n_own) if rows.null_weights is None else np.asarray(rows.null_weights, dtype=float)
    group = strong_labels.astype(np.int64)
    keys, cuts, strengths = [], [], []
    for indptr, indices, data, local in ((rows.diag_indptr, rows.diag_indices, rows.diag_data, True),
                                         (rows.off_indptr, rows.off_indices, rows.off_data, False)):
        weak = np.flatnonzero(np.abs(data) < threshold)
        row = np.searchsorted(indptr, weak, side="right") - 1
        column = indices[weak].astype(np.int64)
        if local:
            column_group, column_u = group[column], u[column]
        else:
            ghosts, where = np.unique(column, return_inverse=True)
            fetched = _owner_values(comm, start, n_own, rows.n_global, np.column_stack([group, u]), ghosts)[where]
            column_group, column_u = fetched[:, 0].astype(np.int64), fetched[:, 1]
        apart = column_group != group[row]
        keys.append(group[row[apart]] * n_strong + column_group[apart])
        cuts.append(-data[weak[apart]] * u[row[apart]] * column_u[apart])
        strengths.append(np.abs(data[weak[apart]]))
    # the directed links between groups (a's group → b's group): their cut and their strongest entry
    key, cut, strength = (np.concatenate(comm.allgather(np.concatenate(x))) for x in (keys, cuts, strengths))
    key, inverse = np.unique(key, return_inverse=True)
    cut, strongest = np.bincount(inverse, weights=cut), np.zeros(len(key))
    np.maximum.at(strongest, inverse, strength)
    source, target = np.divmod(key, n_strong)
    volume = comm.allreduce(np.bincount(group, weights=u * u, minlength=n_strong), op=MPI.SUM)
    component = np.full(n_strong, -1, dtype=np.int64)
    component[group] = labels
    comm.Allreduce(MPI.IN_PLACE, component, op=MPI.MAX)
    of_component = comm.allreduce(np.bincount(labels, weights=u * u, minlength=n_components), op=MPI.SUM)
    found = {}
    for level in range(levels + 1):
        tau = threshold * 10.0 ** (-level)
        joined = strongest >= tau
        graph = sp.coo_matrix((np.ones(int(joined.sum())), (source[joined], target[joined])),
                              shape=(n_strong, n_strong)).tocsr()
        n_groups, merged = _components(graph, directed=False)
        leaving = merged[source] != merged[target]
        group_cut = np.bincount(merged[source[leaving]], weights=cut[leaving], minlength=n_groups)
        group_volume = np.bincount(merged, weights=volume, minlength=n_groups)
        group_link = np.zeros(n_groups)
        np.maximum.at(group_link, merged[source[leaving]], strongest[leaving])
        first = np.zeros(n_groups, dtype=np.int64)
        first[merged[::-1]] = np.arange(n_strong)[::-1]  # a strong group of each merged one
        share = group_volume / of_component[component[first]]
        small = np.flatnonzero(share < 0.5)
        q = group_cut[small] / (group_volume[small] * (1.0 - share[small]))
        for g in small[np.argsort(q, kind="stable")][:count]:
            members = np.flatnonzero(merged == g)
            found.setdefault(tuple(members), (q[np.searchsorted(small, g)], group_link[g]))
    best = sorted(found.items(), key=lambda item: item[1][0])[:count]
    return [(np.array(members, dtype=np.int64), link) for members, (_, link) in best]
