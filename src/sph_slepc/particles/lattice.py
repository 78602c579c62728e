"""Bravais lattices, perfect or jittered (plain NumPy, no MPI).

``Lattice``: periodic or free-surface lattices of four packings, all at the same number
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
  Walls (``wall_model``, ``wall_sides``): planar walls on faces of the box ``[0, n a_j]`` of a
  non-periodic lattice; the fluid stays on the cell centres (jitter below ½ δr keeps it inside),
  the operator imposes the walls (``operator/walls.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .base import Walls, indexed_random, uniform_ball

PACKINGS = ("cubic", "hexagonal", "bcc", "fcc")
#: Jitter (in δr) from which a lattice counts as strongly disordered (``is_strongly_jittered``):
#: λ_max by an unrestarted Lanczos run was honest there (error at most 0.1 of its estimate from
#: jitter 0.05 to 0.5, tol 1e-6 to 1e-10), but not at 0.02 (1.3 times it: docs/solvers.md §3).
STRONG_JITTER = 0.1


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


@dataclass(frozen=True)
class Lattice:
    """A lattice of ``n`` cells per direction (see the module docstring for the geometry)."""

    identity = None  # not held whole: a series of lattices is mapped by position (solve/warm.py)

    dim: int
    n: int
    spacing: float = 1.0
    periodic: bool = True
    packing: str = "cubic"
    jitter: float = 0.0
    seed: int = 0
    wall_model: str | None = None  # walls on the faces ``wall_sides`` of the box (periodic: false)
    wall_sides: tuple = ()
    wall_layers: int = 0  # layers of wall particles (extrapolated, unknowns); 0: as the support needs

    def __post_init__(self):
        _packing(self.packing, self.dim)  # validates the combination
        if self.wall_model is not None and self.periodic:
            raise ValueError("walls need a box with faces (periodic: false): a periodic side has no wall")

    @property
    def walls(self) -> Walls | None:
        """The walls on the box's faces ``[0, extent]``, or None."""
        if self.wall_model is None:
            return None
        return Walls(self.wall_model, tuple(self.wall_sides), tuple(float(x) for x in self.extent), self.wall_layers)

    def wall_particles(self, layers: int) -> np.ndarray:
        """Positions of the wall particles: the lattice continued outward across the walled faces
        for ``layers`` cells (corners where two walled faces meet), at the perfect sites (jitter
        moves the fluid only); the same array on every rank."""
        cells = np.stack(np.meshgrid(*[np.arange(-layers, self.n + layers)] * self.dim, indexing="ij"),
                         axis=-1).reshape(-1, self.dim)
        cells = cells[self.walls.outside_on_walls(cells, self.n)]
        cell, basis = self._geometry
        shift = 0.5 if self.basis_size == 1 else 0.25
        return ((cells[:, None, :] + basis[None, :, :] + shift) * cell).reshape(-1, self.dim)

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
    def uniform_volume(self) -> float:
        """Every particle's volume, δr^d."""
        return self.spacing**self.dim

    def volumes(self, indices) -> np.ndarray:
        """Particle volumes V_b (all δr^d)."""
        return np.full(len(np.asarray(indices)), self.spacing**self.dim)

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

    @property
    def has_exact_theory(self) -> bool:
        """True for a perfect periodic lattice (Eq. (20)) and a perfect cubic one closed by mirror
        walls (``theory/walls.py``)."""
        walls = self.walls
        closed = walls is not None and walls.model == "mirror" and walls.closed and self.packing == "cubic"
        return self.jitter == 0.0 and (self.periodic or closed)

    @property
    def is_perfect_lattice(self) -> bool:
        """True without jitter, periodic or with a free surface (the top of the spectrum is then a
        plateau of near-degenerate values)."""
        return self.jitter == 0.0

    @property
    def is_lattice(self) -> bool:
        """True: the top of the spectrum is the lattice's (exactly degenerate, separated by the
        lattice's structure, or split by jitter), where the nearest-gap estimate was measured
        honest."""
        return True

    @property
    def is_strongly_jittered(self) -> bool:
        """True with jitter ≥ ``STRONG_JITTER``: the random displacements split the lattice's
        degenerate values at the top of the spectrum far beyond any tolerance."""
        return self.jitter >= STRONG_JITTER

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


