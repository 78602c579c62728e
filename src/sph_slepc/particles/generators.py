"""Generated sets with the disorder of SPH runs (plain NumPy/SciPy, no MPI).

Both are periodic 2-D/3-D sets of uniform volume δr^d, made whole and deterministically on every
rank (the same floating-point operations in the same order whatever the number of ranks, so
the set is bit-identical on 1 or 2 ranks), then served by index range.

``TaylorGreenParticles`` (``kind: taylor-green``)
    The cubic n × n lattice, r_a = (k_a + ½) δr in the periodic box [0, L)², L = n δr, carried
    for a time t (in units of L/U) by the exact 2-D Taylor–Green velocity field

        u = U sin(kx) cos(ky) F(t),   v = −U cos(kx) sin(ky) F(t),   k = 2π/L,

    with F = 1 (``reynolds`` absent: the steady inviscid solution of Euler's equations) or the
    viscous decay F = exp(−2νk²t), ν = UL/Re (the Navier–Stokes solution).  The field is
    divergence-free, so the exact map keeps the area of every particle: V = δr² is exact.  The
    decay only slows the particles along the same streamlines, so the viscous position at t is
    the inviscid one at τ = (1 − e^{−2νk²t})/(2νk²), and that is what is integrated: classical
    RK4 with a fixed step (``steps`` steps; by default 1 000 per unit of τ, at least 100), the
    particles independent of each other.  ``integration_error`` is the largest distance, over
    every particle, between the positions at ``steps`` and at half as many steps, over 2⁴ − 1
    (Richardson: the error of the positions used; at the default, n = 101, t = 1: 9e-10 δr).
    The global order is the Morton order of the final positions (a rank's index range is a
    compact region); ``source_index[i]`` is the lattice site particle i started from.

    Every rank integrates every trajectory (10 201 particles, τ = 1: about a second, and half
    as much again for ``integration_error``, computed only when a run prints it).  A rank
    cannot find its halo from its own trajectories alone: the flow stretches distances by up
    to e^{2π U t / L} (the largest singular value of ∇u is Uk), so the particles near a rank's
    own at time t may have started anywhere.

``ShiftedParticles`` (``kind: shifted``)
    Fickian particle shifting (Lind et al. 2012, JCP 231): from the cubic lattice jittered as
    ``Lattice`` does (uniform in a ball of radius jitter·δr, seeded), ``iterations`` times

        δr_a = −D ∇C_a,   C_a = Σ_b V_b W(r_ab),   ∇C_a = Σ_b V_b ∇_a W(r_ab),   D = A h²,

    with the shifting kernel ``shift_kernel`` at h = ``shift_h_over_dr`` δr, V_b = δr^d, each
    step capped at ``max_shift`` δr (Lind et al. cap it the same way), positions wrapped into
    the box.  This is the near-equilibrium disorder of shifted ISPH runs, without a flow.
    Every iteration needs every particle, so the whole set is made on every rank (N up to
    ~10⁵: each iteration is one k-d tree search, pairs sorted so the sums are in a fixed order).
    The global order is the lattice order: particles move about δr, so an index range stays a
    slab along axis 0, and the candidates are found like the lattice's, with the largest
    displacement from the lattice site as margin.  ``max_displacement``, ``concentration_spread``
    (std/mean of C) and ``last_shift`` (largest |δr_a| of the last iteration, / δr) describe it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .base import PointSet, morton_order, periodic_difference, wrap_into_box
from .lattice import Lattice

#: RK4 steps per unit of (inviscid) time L/U when ``steps`` is not given.
TAYLOR_GREEN_STEPS_PER_TIME = 1000
TAYLOR_GREEN_MIN_STEPS = 100


def taylor_green_velocity(xi: np.ndarray) -> np.ndarray:
    """The inviscid Taylor–Green velocity in units of U at points ξ = x/L (period 1)."""
    k = 2.0 * math.pi
    sx, cx = np.sin(k * xi[:, 0]), np.cos(k * xi[:, 0])
    sy, cy = np.sin(k * xi[:, 1]), np.cos(k * xi[:, 1])
    return np.stack([sx * cy, -cx * sy], axis=1)


def rk4(xi: np.ndarray, tau: float, steps: int) -> np.ndarray:
    """Classical RK4 for dξ/dτ = u(ξ), fixed step τ/steps, every point independently."""
    xi = np.array(xi, dtype=float)
    dt = tau / steps
    for _ in range(steps):
        k1 = taylor_green_velocity(xi)
        k2 = taylor_green_velocity(xi + 0.5 * dt * k1)
        k3 = taylor_green_velocity(xi + 0.5 * dt * k2)
        k4 = taylor_green_velocity(xi + dt * k3)
        xi += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return xi


@dataclass(frozen=True)
class TaylorGreenParticles(PointSet):
    """``TaylorGreenParticles(n, spacing=1, time=1, reynolds=None, steps=None)``: see the
    module docstring."""

    n: int
    spacing: float = 1.0
    time: float = 1.0
    reynolds: float | None = None
    steps: int | None = None

    dim = 2

    @property
    def length(self) -> float:
        return self.n * self.spacing

    @property
    def box(self) -> np.ndarray:
        return np.full(2, self.length)

    @property
    def _uniform_by_construction(self) -> bool:
        return True

    @property
    def inviscid_time(self) -> float:
        """τ: the time the steady field takes to carry the particles where the decaying one
        has them at ``time`` (equal to ``time`` when inviscid)."""
        if self.reynolds is None:
            return float(self.time)
        rate = 8.0 * math.pi**2 / self.reynolds  # 2 ν k² in units of U/L
        return float(-math.expm1(-rate * self.time) / rate)

    @property
    def n_steps(self) -> int:
        if self.steps is not None:
            return int(self.steps)
        return max(TAYLOR_GREEN_MIN_STEPS, int(math.ceil(TAYLOR_GREEN_STEPS_PER_TIME * self.inviscid_time)))

    def _start(self) -> np.ndarray:
        return Lattice(2, self.n).positions(np.arange(self.n**2)) / self.n  # ξ = x/L

    def _integrate(self, steps: int) -> np.ndarray:
        return rk4(self._start(), self.inviscid_time, steps)

    @cached_property
    def _made(self):
        xi = self._integrate(self.n_steps)
        x = wrap_into_box(xi * self.length, self.box)
        order = morton_order(x, np.zeros(2), self.box)
        return x[order], order, xi

    def _points(self):
        return self._made[0], None

    @property
    def source_index(self) -> np.ndarray:
        """The lattice site (global index of ``Lattice(2, n)``) each particle started from."""
        return self._made[1]

    @property
    def identity(self) -> np.ndarray:
        """The lattice site each particle started from: the same particle at every ``time``."""
        return self._made[1]

    @cached_property
    def integration_error(self) -> float:
        """Estimated largest position error of the integration (length units), Richardson's for a
        fourth-order method: the largest distance between the positions at s = ``steps`` and at
        c = ⌊s/2⌋ RK4 steps over (s/c)⁴ − 1 (a coarse run costs half the positions' own)."""
        coarse_steps = max(1, self.n_steps // 2)
        d = periodic_difference((self._made[2] - self._integrate(coarse_steps)) * self.length, self.box)
        return float(np.sqrt((d * d).sum(1)).max() / ((self.n_steps / coarse_steps) ** 4 - 1.0))

    @property
    def summary(self) -> str:
        visc = "inviscid" if self.reynolds is None else f"Re = {self.reynolds:g}, τ = {self.inviscid_time:.6g}"
        return (f"Taylor–Green {self.n} × {self.n} at t = {self.time:g} L/U ({visc}), RK4 {self.n_steps} steps, "
                f"integration error ≈ {self.integration_error / self.spacing:.2g} δr")


@dataclass(frozen=True)
class ShiftedParticles(PointSet):
    """``ShiftedParticles(dim, n, spacing=1, jitter=0.25, seed=0, iterations=50,
    coefficient=0.1, shift_kernel='wendland-c2', shift_h_over_dr=1.3, max_shift=0.2)``: see
    the module docstring."""

    dim: int
    n: int
    spacing: float = 1.0
    jitter: float = 0.25
    seed: int = 0
    iterations: int = 50
    coefficient: float = 0.1
    shift_kernel: str = "wendland-c2"
    shift_h_over_dr: float = 1.3
    max_shift: float = 0.2

    def __post_init__(self):
        if self.dim < 2:
            raise ValueError("shifted sets need dim 2 or 3")
        from ..kernels import make_kernel

        support = make_kernel(self.shift_kernel, self.dim, self.shift_h_over_dr, self.spacing).support_radius
        if 2.0 * support >= self.n * self.spacing:
            raise ValueError(f"the shifting kernel's support ({support / self.spacing:g} δr) needs n > {2.0 * support / self.spacing:g}")

    @property
    def _lattice(self) -> Lattice:
        return Lattice(self.dim, self.n, self.spacing, periodic=True, jitter=self.jitter, seed=self.seed)

    @property
    def box(self) -> np.ndarray:
        return self._lattice.extent

    @property
    def _uniform_by_construction(self) -> bool:
        return True

    def _gradient_of_concentration(self, x, kernel, tree_cls):
        box = self.box
        tree = tree_cls(x, boxsize=box)
        pairs = tree.query_pairs(kernel.support_radius, output_type="ndarray")
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs.reshape(0, 2)
        i, j = pairs[:, 0], pairs[:, 1]
        d = periodic_difference(x[i] - x[j], box)
        r = np.sqrt((d * d).sum(1))
        volume = self.spacing**self.dim
        g = (volume * kernel.dw_over_r(r))[:, None] * d  # ∇_a W(r_ab) V_b, for a = i
        grad = np.empty_like(x)
        for axis in range(self.dim):
            grad[:, axis] = np.bincount(i, g[:, axis], len(x)) - np.bincount(j, g[:, axis], len(x))
        conc = kernel.w(np.zeros(1))[0] * volume + np.bincount(i, volume * kernel.w(r), len(x)) + np.bincount(
            j, volume * kernel.w(r), len(x))
        return grad, conc

    @cached_property
    def _made(self):
        from scipy.spatial import cKDTree

        from ..kernels import make_kernel

        kernel = make_kernel(self.shift_kernel, self.dim, self.shift_h_over_dr, self.spacing)
        h = self.shift_h_over_dr * self.spacing
        x = wrap_into_box(self._lattice.positions(np.arange(self._lattice.n_particles)), self.box)
        last = 0.0
        for _ in range(self.iterations):
            grad, _ = self._gradient_of_concentration(x, kernel, cKDTree)
            shift = -self.coefficient * h * h * grad
            size = np.sqrt((shift * shift).sum(1))
            cap = self.max_shift * self.spacing
            shift *= np.minimum(1.0, cap / np.maximum(size, 1e-300))[:, None]
            last = float(min(size.max(), cap) / self.spacing) if len(size) else 0.0
            x = wrap_into_box(x + shift, self.box)
        _, conc = self._gradient_of_concentration(x, kernel, cKDTree)
        sites = Lattice(self.dim, self.n, self.spacing).positions(np.arange(len(x)))
        d = periodic_difference(x - sites, self.box)
        info = {
            "max_displacement": float(np.sqrt((d * d).sum(1)).max()),
            "concentration_spread": float(conc.std() / conc.mean()),
            "last_shift": last,
        }
        return x, info

    def _points(self):
        return self._made[0], None

    @property
    def source_index(self) -> np.ndarray:
        return np.arange(self.n_particles)

    identity = source_index  # the lattice site each particle was shifted from

    @property
    def n_particles(self) -> int:
        return self.n**self.dim

    max_displacement = property(lambda self: self._made[1]["max_displacement"])
    concentration_spread = property(lambda self: self._made[1]["concentration_spread"])
    last_shift = property(lambda self: self._made[1]["last_shift"])

    def neighbour_candidates(self, start: int, end: int, radius: float) -> np.ndarray:
        """The lattice's slab candidates with the largest displacement from the lattice site as
        the jitter margin (every neighbour is within radius + 2 max_displacement of the slab)."""
        margin = self.max_displacement / self.spacing
        lattice = dataclasses.replace(self._lattice, jitter=margin)
        return lattice.neighbour_candidates(start, end, radius)

    @property
    def summary(self) -> str:
        return (f"shifted {'×'.join([str(self.n)] * self.dim)} from jitter {self.jitter:g} δr (seed {self.seed}), "
                f"{self.iterations} iterations, D = {self.coefficient:g} h², h = {self.shift_h_over_dr:g} δr "
                f"({self.shift_kernel}): largest displacement {self.max_displacement / self.spacing:.3g} δr, "
                f"std/mean of C {self.concentration_spread:.2e}, last shift {self.last_shift:.2e} δr")
