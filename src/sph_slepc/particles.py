"""Particle sets (plain NumPy, no MPI).

A particle set is addressed by *global index* ``0 .. N-1``; every set answers for any index
range, so a rank can generate (or read) just its own particles and the halo around them.

* ``Lattice``: periodic or free-surface lattices of four packings, all at the same number
  density ``1/δr^d`` (particle volume ``V = δr^d``):

  ============  ===  ==============================  =======================================
  packing       d    conventional cell (side a)      basis (fractions of the cell)
  ============  ===  ==============================  =======================================
  ``cubic``     any  a = δr (square / cubic)          (0)
  ``hexagonal`` 2    a × a√3, a = (2/√3)^{1/2} δr     (0, 0), (½, ½)
  ``bcc``       3    a³, a = 2^{1/3} δr               (0,0,0), (½,½,½)
  ``fcc``       3    a³, a = 4^{1/3} δr               (0,0,0), (½,½,0), (½,0,½), (0,½,½)
  ============  ===  ==============================  =======================================

  ``n`` cells per direction, ``N = (basis size) n^d``; for ``cubic`` the positions are
  ``r_a = (k_a + 1/2) δr`` as in the paper.  Global order: cell index lexicographic, axis 0
  slowest, then the basis index, so that an index range is a slab along axis 0.
  Optional jitter: each particle is moved uniformly within a ball of radius ``jitter·δr``,
  drawn from a random stream keyed by ``(seed, block of 4096 indices)``: reproducible whatever
  the number of ranks.  Periodic positions are wrapped into the box.
* ``FileParticles``: positions read with meshio from a user's snapshot (every rank reads the
  file; the rows are split by index range).
"""
from __future__ import annotations

import contextlib
import io
import math
import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np

PACKINGS = ("cubic", "hexagonal", "bcc", "fcc")
_JITTER_BLOCK = 4096


def _packing(packing: str, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """(cell side ratios a_j/a, basis fractions) of a packing."""
    if packing == "cubic":
        return np.ones(dim), np.zeros((1, dim))
    if packing == "hexagonal" and dim == 2:
        return np.array([1.0, math.sqrt(3.0)]), np.array([[0.0, 0.0], [0.5, 0.5]])
    if packing == "bcc" and dim == 3:
        return np.ones(3), np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]])
    if packing == "fcc" and dim == 3:
        basis = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]
        return np.ones(3), np.array(basis)
    allowed = {"hexagonal": "2", "bcc": "3", "fcc": "3"}.get(packing)
    raise ValueError(f"packing {packing!r} needs dim {allowed}" if allowed else f"unknown packing {packing!r}")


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
    not depend on which rank asks for it."""
    indices = np.asarray(indices, dtype=np.int64)
    blocks = indices // _JITTER_BLOCK
    out = draw(np.random.default_rng([*key, 0]), 0) if len(indices) == 0 else None
    for block in np.unique(blocks):
        table = draw(np.random.default_rng([*key, int(block)]), _JITTER_BLOCK)
        if out is None:
            out = np.empty((len(indices),) + table.shape[1:], dtype=table.dtype)
        sel = blocks == block
        out[sel] = table[indices[sel] - block * _JITTER_BLOCK]
    return out


@dataclass(frozen=True)
class Lattice:
    """A lattice of ``n`` cells per direction (see the module docstring for the geometry)."""

    dim: int
    n: int
    spacing: float = 1.0
    periodic: bool = True
    packing: str = "cubic"
    jitter: float = 0.0
    seed: int = 0

    def __post_init__(self):
        _packing(self.packing, self.dim)  # validates the combination

    @cached_property
    def _geometry(self):
        ratios, basis = _packing(self.packing, self.dim)
        a = self.spacing * (len(basis) / np.prod(ratios)) ** (1.0 / self.dim)
        return a * ratios, basis

    @property
    def cell(self) -> np.ndarray:
        """Side lengths of the conventional cell."""
        return self._geometry[0]

    @property
    def basis_size(self) -> int:
        return len(self._geometry[1])

    @property
    def n_particles(self) -> int:
        return self.basis_size * self.n**self.dim

    @property
    def volume(self) -> float:
        """Particle volume V = δr^d."""
        return self.spacing**self.dim

    @property
    def extent(self) -> np.ndarray:
        """Box side lengths n a_j (the periodic box when ``periodic``)."""
        return self.n * self.cell

    @property
    def box(self) -> np.ndarray | None:
        """Periodic box, or None for free-surface sets."""
        return self.extent if self.periodic else None

    @property
    def is_perfect_periodic_lattice(self) -> bool:
        """True when the exact lattice theory (Eq. (20)) applies."""
        return self.periodic and self.jitter == 0.0

    def _cells(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cell_flat, b = np.divmod(indices, self.basis_size)
        cells = np.stack(np.unravel_index(cell_flat, (self.n,) * self.dim), axis=1)
        return cells, b

    def positions(self, indices) -> np.ndarray:
        """Positions of the particles with these global indices, shape (len, d)."""
        indices = np.asarray(indices, dtype=np.int64)
        cells, b = self._cells(indices)
        cell, basis = self._geometry
        shift = 0.5 if self.basis_size == 1 else 0.25
        x = (cells + basis[b] + shift) * cell
        if self.jitter > 0.0:
            x += self.jitter * self.spacing * self._unit_jitter(indices)
            if self.periodic:
                x = np.mod(x, self.extent)
        return x

    def _unit_jitter(self, indices: np.ndarray) -> np.ndarray:
        return indexed_random((self.seed,), indices, lambda rng, m: uniform_ball(rng, m, self.dim))

    def neighbour_candidates(self, start: int, end: int, radius: float) -> np.ndarray:
        """Sorted global indices of every particle that may lie within ``radius`` of a particle
        in [start, end) (own particles included), found from the slabs along axis 0."""
        per_plane = self.n_particles // self.n
        if end <= start:
            return np.zeros(0, dtype=np.int64)
        lo, hi = start // per_plane, (end - 1) // per_plane
        margin = int(math.ceil((radius + 2.0 * self.jitter * self.spacing) / self.cell[0]))
        planes = np.arange(lo - margin, hi + margin + 1)
        if self.periodic:
            planes = np.unique(np.mod(planes, self.n))
        else:
            planes = planes[(planes >= 0) & (planes < self.n)]
        return (planes[:, None] * per_plane + np.arange(per_plane)[None, :]).ravel()


class ParticleFileError(ValueError):
    """A particle file that cannot be read or is not a particle set."""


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


@dataclass(frozen=True)
class FileParticles:
    """Particles read from a file by meshio (its points' first ``dim`` coordinates).

    Volumes are uniform, ``V = spacing^d``; ``box`` (side lengths, origin at 0) makes the set
    periodic, and positions are wrapped into it.  The global order is the file's points sorted
    along a Morton curve, so that each rank's rows are a compact region; ``source_index[i]`` is
    the file's index of particle i.
    """

    path: str
    dim: int
    spacing: float
    box_lengths: tuple | None = None

    @cached_property
    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        import meshio

        if not os.path.isfile(self.path):
            raise ParticleFileError(f"{self.path}: no such file")
        said = io.StringIO()
        try:
            with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
                mesh = meshio.read(self.path)
        except (Exception, SystemExit) as exc:  # meshio raises many types, or prints and exits
            why = " ".join(said.getvalue().split()) or str(exc) or type(exc).__name__
            raise ParticleFileError(f"{self.path}: meshio cannot read it ({why})") from None
        points = np.asarray(mesh.points, dtype=float)
        if points.ndim != 2 or points.shape[0] == 0 or points.shape[1] < self.dim:
            raise ParticleFileError(f"{self.path}: needs at least one point with {self.dim} coordinates")
        x = np.ascontiguousarray(points[:, : self.dim])
        if not np.all(np.isfinite(x)):
            raise ParticleFileError(f"{self.path}: has coordinates that are not finite numbers")
        if self.box_lengths is not None:
            lower, extent = np.zeros(self.dim), np.asarray(self.box_lengths, dtype=float)
            x = np.mod(x, extent)
        else:
            lower, extent = x.min(0), np.maximum(np.ptp(x, axis=0), 1e-300)
        order = morton_order(x, lower, extent)
        return x[order], order

    def check(self) -> None:
        """Read the file now (raises ParticleFileError)."""
        self._read

    periodic = property(lambda self: self.box_lengths is not None)
    n_particles = property(lambda self: len(self._read[0]))
    volume = property(lambda self: self.spacing**self.dim)
    box = property(lambda self: None if self.box_lengths is None else np.asarray(self.box_lengths, float))
    is_perfect_periodic_lattice = property(lambda self: False)
    source_index = property(lambda self: self._read[1])

    @property
    def extent(self) -> np.ndarray:
        """Side lengths: the periodic box, or the bounding box of the points."""
        return self.box if self.box is not None else np.ptp(self._read[0], axis=0)

    def positions(self, indices) -> np.ndarray:
        return self._read[0][np.asarray(indices, dtype=np.int64)]

    def neighbour_candidates(self, start: int, end: int, radius: float) -> np.ndarray:
        """Indices of the particles within ``radius`` (per axis, minimum image) of the bounding
        box of particles [start, end), own ones included."""
        x = self._read[0]
        if end <= start:
            return np.zeros(0, dtype=np.int64)
        own = x[start:end]
        lo, hi = own.min(0), own.max(0)
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        delta = x - centre
        near = np.ones(len(x), dtype=bool)
        for axis in range(self.dim):
            d = delta[:, axis]
            if self.box_lengths is not None:
                length = self.box_lengths[axis]
                if half[axis] + radius >= 0.5 * length:
                    continue  # every particle is near along this axis
                d = d - length * np.round(d / length)
            near &= np.abs(d) < half[axis] + radius
        near[start:end] = True
        return np.nonzero(near)[0]
