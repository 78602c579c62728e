"""What every kind of particle set shares (plain NumPy): index ranges, random streams attached to
global indices, the Morton order, the checks of a set of points, and ``PointSet``, a set held
whole (positions and volumes) on every rank, which files and generated sets are."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_JITTER_BLOCK = 4096


class ParticleFileError(ValueError):
    """A particle file that cannot be read or is not a particle set.

    ``key`` names the case-file key at fault (``path``, ``volumes``, ``array``, ``box``, ...):
    the case loader turns the error into ``FILE: particles.KEY: message``."""

    def __init__(self, message: str, key: str = "path"):
        super().__init__(message)
        self.key = key


class NonUniformVolumeError(ValueError):
    """``volume`` asked of a set whose particle volumes differ (use ``volumes(indices)``)."""


def ownership_range(n_global: int, rank: int, size: int) -> tuple[int, int]:
    """Contiguous block [start, end) of rank ``rank`` (PETSc's default split)."""
    base, extra = divmod(n_global, size)
    start = rank * base + min(rank, extra)
    return start, start + base + (1 if rank < extra else 0)


def uniform_ball(rng: np.random.Generator, count: int, dim: int) -> np.ndarray:
    """``count`` points uniform in the unit ball of R^dim."""
    direction = rng.standard_normal((count, dim))
    norm = np.linalg.norm(direction, axis=1)
    norm[norm == 0.0] = 1.0
    radius = rng.random(count) ** (1.0 / dim)
    return direction * (radius / norm)[:, None]


def indexed_random(key: tuple, indices: np.ndarray, draw) -> np.ndarray:
    """Random values attached to global indices: ``draw(rng, m)`` gives m rows from the stream
    keyed by ``key + (block,)`` for each block of 4096 indices, so the value at an index does
    not depend on which rank asks for it.  The indices are grouped by block once (a sort,
    none when they are in order), not by a mask over all of them for each block: that was
    O(N²/4096), 34 s for 5 · 10⁶ indices (one rank's rows at 2-D N = 10⁷) against 0.6 s at 10⁶."""
    indices = np.asarray(indices, dtype=np.int64)
    if len(indices) == 0:
        return draw(np.random.default_rng([*key, 0]), 0)
    blocks = indices // _JITTER_BLOCK
    order = None if np.all(blocks[1:] >= blocks[:-1]) else np.argsort(blocks, kind="stable")
    grouped = blocks if order is None else blocks[order]
    edges = np.flatnonzero(np.r_[True, grouped[1:] != grouped[:-1], True])
    out = None
    for lo, hi in zip(edges[:-1].tolist(), edges[1:].tolist()):
        block = int(grouped[lo])
        table = draw(np.random.default_rng([*key, block]), _JITTER_BLOCK)
        if out is None:
            out = np.empty((len(indices),) + table.shape[1:], dtype=table.dtype)
        sel = slice(lo, hi) if order is None else order[lo:hi]
        out[sel] = table[indices[sel] - block * _JITTER_BLOCK]
    return out


def morton_order(x: np.ndarray, lower: np.ndarray, extent: np.ndarray, bits: int = 10) -> np.ndarray:
    """The permutation that sorts points along a Morton (Z-order) curve of 2^bits cells a side:
    an index range of the sorted points is then a compact region of space."""
    dim = x.shape[1]
    cells = np.clip(((x - lower) / extent * (1 << bits)).astype(np.int64), 0, (1 << bits) - 1)
    code = np.zeros(len(x), dtype=np.int64)
    for bit in range(bits):
        for axis in range(dim):
            code |= ((cells[:, axis] >> bit) & 1) << (bit * dim + axis)
    return np.argsort(code, kind="stable")


def wrap_into_box(x: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Positions mapped into [0, L) per axis (``np.mod`` can return L itself for -tiny)."""
    x = np.mod(x, box)
    return np.where(x >= box, x - box, x)


def outside_box(x: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Mask of the points with a coordinate outside [0, L)."""
    return np.any((x < 0.0) | (x >= box), axis=1)


def coincident_pair(x: np.ndarray) -> tuple[int, int] | None:
    """Two indices of points with exactly equal coordinates, or None."""
    if len(x) < 2:
        return None
    order = np.lexsort(x.T[::-1])
    same = np.all(x[order[1:]] == x[order[:-1]], axis=1)
    if not same.any():
        return None
    k = int(np.argmax(same))
    a, b = sorted((int(order[k]), int(order[k + 1])))
    return a, b


def box_candidates(x: np.ndarray, start: int, end: int, radius: float, box) -> np.ndarray:
    """Indices of the points within ``radius`` (per axis, minimum image when ``box``) of the
    bounding box of points [start, end), those included: every neighbour of them, and more."""
    if end <= start:
        return np.zeros(0, dtype=np.int64)
    own = x[start:end]
    lo, hi = own.min(0), own.max(0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    delta = x - centre
    near = np.ones(len(x), dtype=bool)
    for axis in range(x.shape[1]):
        d = delta[:, axis]
        if box is not None:
            length = box[axis]
            if half[axis] + radius >= 0.5 * length:
                continue  # every particle is near along this axis
            d = d - length * np.round(d / length)
        near &= np.abs(d) < half[axis] + radius
    near[start:end] = True
    return np.nonzero(near)[0]


#: The faces of a box, by axis and side: ``x-`` is the plane x = 0, ``x+`` the plane x = L_x.
WALL_SIDES = ("x-", "x+", "y-", "y+", "z-", "z+")
#: How the operator imposes walls (``operator/walls.py``): mirror images, dummy wall particles
#: whose pressure is extrapolated from the fluid, or dummy wall particles that are unknowns too.
WALL_MODELS = ("mirror", "extrapolated", "unknowns")


@dataclass(frozen=True)
class Walls:
    """Planar walls on faces of the box ``[0, lengths]`` of a set (plain data; the operator
    imposes them by ``model``): ``sides`` names the walled faces (``WALL_SIDES``)."""

    model: str
    sides: tuple
    lengths: tuple
    layers: int = 0  # layers of wall particles (extrapolated, unknowns); 0: as many as the support needs

    def __post_init__(self):
        dim = len(self.lengths)
        bad = [s for s in self.sides if s not in WALL_SIDES[: 2 * dim]]
        if bad:
            raise ValueError(f"no side {bad[0]} in {dim}-D (sides: {', '.join(WALL_SIDES[: 2 * dim])})")
        if self.model not in WALL_MODELS:
            raise ValueError(f"unknown wall model {self.model!r} (allowed: {', '.join(WALL_MODELS)})")

    def walled(self, axis: int) -> tuple[bool, bool]:
        """(a wall at x_axis = 0, a wall at x_axis = L_axis)."""
        return WALL_SIDES[2 * axis] in self.sides, WALL_SIDES[2 * axis + 1] in self.sides

    @property
    def closed(self) -> bool:
        """True when every face of the box is a wall."""
        return len(set(self.sides)) == 2 * len(self.lengths)

    def describe(self) -> str:
        return f"{self.model} walls on {', '.join(s for s in WALL_SIDES if s in self.sides)}"

    def outside_on_walls(self, cells: np.ndarray, n: int) -> np.ndarray:
        """Mask of the cell indices (rows, ``n`` cells a direction inside) that lie outside the
        box only across walled faces (a site beyond a free face is no wall particle)."""
        ok = np.ones(len(cells), dtype=bool)
        outside = np.zeros(len(cells), dtype=bool)
        for axis in range(len(self.lengths)):
            lower, upper = self.walled(axis)
            below, above = cells[:, axis] < 0, cells[:, axis] >= n
            ok &= (~below | lower) & (~above | upper)
            outside |= below | above
        return ok & outside


class PointSet:
    """A particle set held whole on every rank; a subclass provides ``dim``, ``spacing``,
    ``box`` (side lengths or None) and ``_points()`` -> (positions in global order, volumes in
    global order or None for uniform ``δr^d``).  Neighbour candidates are found from the
    bounding box of an index range, so the global order should keep ranges compact."""

    dim: int
    spacing: float
    walls = None  # a file's walls: not yet (Walls for lattices)
    identity = None  # each particle's identity across the snapshots of a series, in global order, or None

    def _points(self) -> tuple[np.ndarray, np.ndarray | None]:  # pragma: no cover
        raise NotImplementedError

    @property
    def _uniform_by_construction(self) -> bool:
        """True when every volume is δr^d whatever the points (no need to make them to know)."""
        return False

    @property
    def box(self) -> np.ndarray | None:  # pragma: no cover
        raise NotImplementedError

    @property
    def periodic(self) -> bool:
        return self.box is not None

    @property
    def n_particles(self) -> int:
        return len(self._points()[0])

    @property
    def is_perfect_periodic_lattice(self) -> bool:
        return False

    @property
    def is_perfect_lattice(self) -> bool:
        return False

    @property
    def has_exact_theory(self) -> bool:
        return False

    @property
    def is_lattice(self) -> bool:
        return False

    @property
    def is_strongly_jittered(self) -> bool:
        return False

    @property
    def extent(self) -> np.ndarray:
        """Side lengths: the periodic box, or the bounding box of the points."""
        return self.box if self.box is not None else np.ptp(self._points()[0], axis=0)

    def positions(self, indices) -> np.ndarray:
        """Positions of the particles with these global indices, shape (len, d)."""
        return self._points()[0][np.asarray(indices, dtype=np.int64)]

    def volumes(self, indices) -> np.ndarray:
        """Particle volumes V_b of these global indices."""
        indices = np.asarray(indices, dtype=np.int64)
        v = None if self._uniform_by_construction else self._points()[1]
        if v is None:
            return np.full(len(indices), self.spacing**self.dim)
        return v[indices]

    @property
    def uniform_volume(self) -> float | None:
        """The volume every particle has (δr^d for uniform volumes, or the common value of
        the volume field when all are exactly equal), else None."""
        v = None if self._uniform_by_construction else self._points()[1]
        if v is None:
            return self.spacing**self.dim
        return float(v[0]) if len(v) and np.all(v == v[0]) else None

    @property
    def volume(self) -> float:
        """The uniform particle volume; raises NonUniformVolumeError when volumes differ."""
        v = self.uniform_volume
        if v is None:
            vols = self._points()[1]
            raise NonUniformVolumeError(
                f"particle volumes differ ({vols.min():.6g} to {vols.max():.6g}): there is no single "
                "volume; use volumes(indices)"
            )
        return v

    def neighbour_candidates(self, start: int, end: int, radius: float) -> np.ndarray:
        """Indices of the particles within ``radius`` (per axis, minimum image) of the bounding
        box of particles [start, end), own ones included."""
        return box_candidates(self._points()[0], start, end, radius, self.box)


def periodic_difference(d: np.ndarray, box) -> np.ndarray:
    """Minimum-image difference vectors."""
    if box is None:
        return d
    return d - box * np.round(d / box)
