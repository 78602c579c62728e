"""What one snapshot's run hands to the next of a series, and its mapping onto the next
snapshot's particles (plain NumPy/SciPy, no PETSc, no MPI).

``Carried`` holds, in the snapshot's global order, each particle's identity (or None), its
position, and per solve (``lambda_min``, ``lambda_max``) the converged Ritz vectors as fields
p = V^-½ y (y the eigenvector of the symmetrised S = V^½ (−L) V^-½ with per-particle volumes,
docs/theory.md §8; y itself for uniform volumes; 0 on removed rows), their Ritz values, and the
residual tolerance the solve ended with; and the λ_min solve's set-up preconditioner
(``solve/petsc/reuse.py``: a PETSc object, the one thing here that is not NumPy).  Fields, not vectors of S, are what carries over: the
next snapshot's vector is V'^½ p at its own particles (``start_vectors``).

The mapping (``previous_index``): a particle of the next snapshot takes the value of the previous
particle with the same identity (PySPH ``gid``, DualSPHysics ``Idp``, SPHinXsys particle ids:
``particles.IDENTITY_FIELDS``); one without (no identity in either file, or a new particle: inflow)
takes the value of the nearest previous particle (a k-d tree, minimum image in a periodic box),
so the two snapshots may have different N.  ``Carried.earlier`` is the snapshot before's state
(when that run was warm started too): its vectors, mapped the same way, span with the previous
ones the extrapolation in time 2 y(t₁) − y(t₀) (``extrapolated``), whose error is second order in
the step.  The start is only a guess: every value and residual is still the next snapshot's own
matrix's.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass
class Carried:
    """A run's state for the next snapshot; every array in the run's global order, the same on
    every rank.  ``fields[name]``: (N, k) columns nearest the end first; ``values[name]``: their
    Ritz values (an array, nearest the end first); ``residual_tols[name]``: the relative residual
    tolerance the solve ended with."""

    positions: np.ndarray
    box: np.ndarray | None = None
    identity: np.ndarray | None = None
    fields: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    residual_tols: dict = field(default_factory=dict)
    methods: dict = field(default_factory=dict)
    relative_errors: dict = field(default_factory=dict)
    preconditioner: object = None  # λ_min's set-up hierarchy (solve/petsc/reuse.py), or None
    earlier: "Carried | None" = None  # the snapshot before this one's (its own earlier and hierarchy dropped)

    @property
    def n_particles(self) -> int:
        return len(self.positions)

    @property
    def nbytes(self) -> int:
        """The bytes of its arrays and of the snapshot before's (``earlier``), held on every rank; the
        carried hierarchy (``preconditioner``, PETSc's) is not counted."""
        arrays = [self.positions, self.identity, self.box, *self.fields.values()]
        own = sum(a.nbytes for a in arrays if isinstance(a, np.ndarray))
        return own + (self.earlier.nbytes if self.earlier is not None else 0)

    def as_earlier(self) -> "Carried":
        """This state as the next snapshot's ``earlier``: the same arrays, no hierarchy, no chain."""
        return replace(self, preconditioner=None, earlier=None)


@dataclass
class Mapping:
    """For each particle of the next snapshot, the previous particle it takes its values from
    (``index``); ``by_identity`` of them matched by identity, the others by position."""

    index: np.ndarray
    by_identity: int
    by_position: int
    max_distance: float  # the largest distance of a particle matched by position (0: none)

    def describe(self, spacing: float) -> str:
        line = f"{self.by_identity} particles matched by identity, {self.by_position} by position"
        if self.by_position:
            line += f" (nearest previous particle, at most {self.max_distance / spacing:.3g} δr away)"
        return line


#: A warm start is used only while the particles moved at most this far on average (in δr) since
#: the previous snapshot; a carried multigrid hierarchy only while they moved at most this far
#: since it was built.  Measured (docs/performance.md, "Warm starts"): 0.1–0.15 δr between the
#: snapshots of a smooth series, where the mapped λ_min start is 70× closer than the box modes;
#: 5–7 δr between PySPH's SISPH outputs 0.1 L/U apart, where it is farther and a reused hierarchy
#: took 888 Davidson steps against 29.  The bound lies between; it is not tuned.
MAX_MEAN_DISPLACEMENT = 1.0


def mean_displacement(carried: "Carried", positions: np.ndarray, previous: np.ndarray, box=None) -> tuple:
    """(Σ |x_a − x_prev(a)|, count) over ``positions`` and their previous particles (``previous``:
    ``Mapping.index``), minimum image in a periodic ``box`` the two snapshots share."""
    if not len(positions):
        return 0.0, 0
    d = np.asarray(positions, dtype=float) - carried.positions[np.asarray(previous, dtype=np.int64)]
    box = _shared_box(carried, box)
    if box is not None:
        d -= box * np.round(d / box)
    return float(np.linalg.norm(d, axis=1).sum()), len(d)


def _shared_box(carried: "Carried", box) -> np.ndarray | None:
    """The periodic box of both snapshots (minimum images apply), or None when either has none or
    they differ."""
    if box is None or carried.box is None or not np.array_equal(np.asarray(box, float), np.asarray(carried.box, float)):
        return None
    return np.asarray(box, dtype=float)


def unique_identity(identity) -> np.ndarray | None:
    """``identity`` as int64 when every value is a finite integer and no two are equal, else None
    (a file whose id field is not one cannot be matched by it)."""
    if identity is None:
        return None
    values = np.asarray(identity)
    if values.ndim != 1 or not np.issubdtype(values.dtype, np.number):
        return None
    if not np.issubdtype(values.dtype, np.integer):
        if not np.all(np.isfinite(values)) or np.any(values != np.round(values)):
            return None
    values = values.astype(np.int64)
    if len(np.unique(values)) != len(values):
        return None
    return values


def _nearest(previous: np.ndarray, points: np.ndarray, box) -> tuple[np.ndarray, np.ndarray]:
    """(index of the nearest previous point, distance) for each of ``points`` (minimum image in
    the periodic ``box``)."""
    from scipy.spatial import cKDTree

    if box is not None:
        box = np.asarray(box, dtype=float)
        tree = cKDTree(np.mod(previous, box), boxsize=box)
        distance, index = tree.query(np.mod(points, box))
    else:
        distance, index = cKDTree(previous).query(points)
    return np.asarray(index, dtype=np.int64), np.asarray(distance, dtype=float)


def previous_index(carried: Carried, positions: np.ndarray, identity=None, box=None) -> Mapping:
    """The previous particle of each of the next snapshot's particles (``positions``, its global
    order; ``identity`` or None; ``box``: its periodic box or None): by identity where both
    snapshots have one and the previous has the particle's, else the nearest previous one."""
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    index = np.full(n, -1, dtype=np.int64)
    old, new = unique_identity(carried.identity), unique_identity(identity)
    if old is not None and new is not None and len(old):
        order = np.argsort(old, kind="stable")
        where = np.clip(np.searchsorted(old[order], new), 0, len(old) - 1)
        found = old[order][where] == new
        index[found] = order[where[found]]
    missing = index < 0
    distance = 0.0
    if missing.any():
        near, d = _nearest(carried.positions, positions[missing], _shared_box(carried, box))
        index[missing] = near
        distance = float(d.max())
    by_position = int(missing.sum())
    return Mapping(index, n - by_position, by_position, distance)


def fields_of(vectors: np.ndarray, kept: np.ndarray | None, weights: np.ndarray | None) -> np.ndarray:
    """The (N, k) fields p = V^-½ y of the (n_kept, k) vectors ``vectors`` of the operator's rows
    in global order, 0 on the removed particles (``kept``: mask of those not removed, or None
    for all), ``weights`` V^½ of every particle (or None: uniform volumes, p = y)."""
    vectors = np.asarray(vectors, dtype=float).reshape(len(vectors), -1)
    if kept is None:
        full = vectors.copy()
    else:
        full = np.zeros((len(kept), vectors.shape[1]))
        full[np.asarray(kept, dtype=bool)] = vectors
    if weights is not None:
        full /= np.asarray(weights, dtype=float)[:, None]
    return full


def start_vectors(carried: Carried, name: str, mapping: Mapping, rows: np.ndarray,
                  weights: np.ndarray | None) -> np.ndarray | None:
    """The (len(rows), k) start of solve ``name`` at the next snapshot's particles ``rows`` (indices
    into ``mapping.index``, e.g. a rank's kept rows): the mapped fields times V'^½ there
    (``weights``, or None for uniform volumes); None when nothing of that solve was carried.
    With ``basis`` = (B_old at every previous particle, B_new at ``rows``), smooth functions of
    position (the box's lowest modes), a field is split into its smooth part B C (``smooth_part``),
    evaluated at the new positions, and the rest, mapped: a particle that moved by δx keeps its
    own share of the rough part while the smooth part is not shifted by ∇p·δx."""
    fields = carried.fields.get(name)
    if fields is None or fields.shape[1] == 0:
        return None
    out = fields[mapping.index[np.asarray(rows, dtype=np.int64)]]
    if weights is not None:
        out = out * np.asarray(weights, dtype=float)[:, None]
    return np.ascontiguousarray(out)


#: The top of a set that is not a lattice counts as separated when its two largest values are at
#: least this many times ``tol`` apart (relative): no plateau of near-degenerate values there, on
#: which a solve started from few vectors could converge on a lower member (the 1-value solves
#: that did so were off by twice their estimate, on plateaus a few ``tol`` wide: docs/solvers.md
#: §3).  Measured: 1.9e-4 (19 000 ``tol`` at 1e-8) on the SISPH run from a perturbed lattice,
#: within 8.5e-9 on the one from a perfect lattice.
SEPARATED_TOP = 100.0


def separated_top(values, tol: float) -> bool:
    """Whether the top Ritz values ``values`` (largest first) of a snapshot's λ_max solve hold
    two values at least ``SEPARATED_TOP · tol`` apart, relative: the next snapshot's λ_max may be
    solved for the top two values alone, from their two vectors (``top_left_separated``)."""
    values = np.asarray(values, dtype=float)
    return bool(len(values) >= 2 and np.all(np.isfinite(values[:2])) and values[0] > 0.0
                and values[0] - values[1] >= SEPARATED_TOP * tol * values[0])


def top_left_separated(previous, values, tol: float) -> str:
    """Why the top two values ``values`` of a λ_max solve started from the previous snapshot's top
    two vectors (whose values were ``previous``) are not to be trusted ('' when they are): the
    two are no longer ``SEPARATED_TOP · tol`` apart (a plateau may hide a larger member), or the
    largest moved by more than half the previous gap (it may have left its branch for another)."""
    if not separated_top(values, tol):
        return "its top two values are no longer separated"
    moved, gap = abs(values[0] - previous[0]), previous[0] - previous[1]
    if moved > 0.5 * gap:
        return f"its largest value moved by {moved / previous[0]:.1e} (relative), more than half the previous gap"
    return ""


def extrapolated(latest: np.ndarray, earlier: np.ndarray, dot) -> np.ndarray:
    """The linear extrapolation 2 y₁ − s y₂ in time of a unit eigenvector from the latest snapshot's
    (``latest``, mapped) and the one before's (``earlier``, mapped), s = sign⟨y₁, y₂⟩ (an eigenvector's
    sign is arbitrary); ``dot(a, b)``: the global inner product.  The start's error is then second
    order in the step between snapshots, not first (docs/performance.md, "Warm starts")."""
    s = 1.0 if dot(latest, earlier) >= 0.0 else -1.0
    return 2.0 * latest - s * earlier


def residual_weighted(columns: np.ndarray, relative_residuals: np.ndarray) -> np.ndarray:
    """One start vector for a Krylov solve that starts from one: Σ_j y_j r_min/r_j, each mapped
    unit eigenvector y_j weighted by the inverse of its relative residual r_j on the new operator.
    Each vector's error then enters the start at its own level only: a nearly exact top vector is
    not spoiled by the rougher ones, and they are not lost beneath it (measured, docs/performance.md:
    from the top vector alone Krylov–Schur took 3 restarts at most snapshots but 10–11 at some, the
    next two values growing only from its error; from these weights 6 at every snapshot)."""
    columns = np.asarray(columns, dtype=float).reshape(len(columns), -1)
    r = np.maximum(np.asarray(relative_residuals, dtype=float), np.finfo(float).tiny)
    r = np.where(np.isfinite(r), r, np.inf)
    return columns @ (r.min() / r)


__all__ = ["Carried", "Mapping", "SEPARATED_TOP", "extrapolated", "fields_of", "previous_index", "residual_weighted",
           "separated_top", "start_vectors", "top_left_separated", "unique_identity"]
