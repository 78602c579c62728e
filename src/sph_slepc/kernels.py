"""SPH smoothing kernels in d = 1, 2, 3 (plain NumPy, no MPI).

Every kernel is radial, ``w(r) = alpha_d / h^d f(q)`` with ``q = r/h``, normalised so that
``∫_{R^d} w = 1``.  The quantities the SPH Laplacian needs are

* ``w'(r) = dw/dr`` (``<= 0``),
* ``w'(r)/r`` with its finite limit at ``r -> 0`` (the weight of Eq. (2)),
* ``sigma^2 = (1/d) ∫ r^2 w`` (Eq. (26)) and ``F_inf = -2 sigma^2 ∫ w'(r)/r`` (Eq. (33)).

Polynomial kernels (Wendland C2/C4/C6, cubic and quintic B-splines) are stored as piecewise
polynomials in ``q``; normalisation, ``sigma^2`` and ``F_inf`` are integrated exactly (Gauss-
Legendre on each piece).  The Gaussian ``exp(-q^2) / (pi^{d/2} h^d)`` has infinite support: the
matrix truncates it at ``GAUSSIAN_TRUNCATION * h`` (= 3h, where ``w/w(0) = e^-9 = 1.2e-4``), while
``sigma^2 = h^2/2`` and ``F_inf = 2`` are those of the untruncated kernel, as in the theory.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from numpy.polynomial import Polynomial

KERNEL_NAMES = (
    "wendland-c2",
    "wendland-c4",
    "wendland-c6",
    "cubic-spline",
    "quintic-spline",
    "gaussian",
)

#: Support radius of the truncated Gaussian in the matrix, in units of h.
GAUSSIAN_TRUNCATION = 3.0
#: Radius (in h) beyond which the untruncated Gaussian is negligible in integrals (e^-144).
GAUSSIAN_INTEGRATION_RADIUS = 12.0


def sphere_area(dim: int) -> float:
    """|S^{d-1}|: 2, 2π, 4π for d = 1, 2, 3."""
    return {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[dim]


def _wendland_factors(name: str, dim: int) -> tuple[int, Polynomial]:
    """Wendland ψ_{d,k}(t) = (1 - t)^m P(t), t = q/2 in [0, 1] (Wendland 1995; Dehnen & Aly 2012)."""
    if dim == 1:
        table = {
            "wendland-c2": (3, [1.0, 3.0]),
            "wendland-c4": (5, [1.0, 5.0, 8.0]),
            "wendland-c6": (7, [1.0, 7.0, 19.0, 21.0]),
        }
    else:
        table = {
            "wendland-c2": (4, [1.0, 4.0]),
            "wendland-c4": (6, [1.0, 6.0, 35.0 / 3.0]),
            "wendland-c6": (8, [1.0, 8.0, 25.0, 32.0]),
        }
    m, p = table[name]
    return m, Polynomial(p)


class _Piece:
    """f(q), f'(q) and f'(q)/q of one polynomial piece on [lo, hi)."""

    def __init__(self, lo, hi, f, df, g=None):
        self.lo, self.hi, self.f, self.df = lo, hi, f, df
        self.g = g if g is not None else (lambda q: df(q) / q)


def _wendland_piece(name: str, dim: int) -> _Piece:
    # f = (1-t)^m P(t), t = q/2: f'(q) = ½ (1-t)^(m-1) D(t), D = -m P + (1-t) P' = t E(t),
    # so f'(q)/q = ¼ (1-t)^(m-1) E(t): factored, with no cancellation near t = 1 or t = 0.
    # The coefficients are rescaled from t to q by powers of 2 (exact), so that the matrix's
    # hot loop (f'(q)/q of every pair) is one Horner pass and integer powers by multiplication.
    m, p = _wendland_factors(name, dim)
    dpoly = -m * p + Polynomial([1.0, -1.0]) * p.deriv()
    assert abs(dpoly.coef[0]) < 1e-12
    pc = p.coef * 0.5 ** np.arange(len(p.coef))
    ec = 0.25 * dpoly.coef[1:] * 0.5 ** np.arange(len(dpoly.coef) - 1)
    polyval = np.polynomial.polynomial.polyval
    return _Piece(
        0.0,
        2.0,
        lambda q: _power(1.0 - 0.5 * q, m) * polyval(q, pc),
        lambda q: q * _power(1.0 - 0.5 * q, m - 1) * polyval(q, ec),
        lambda q: _power(1.0 - 0.5 * q, m - 1) * polyval(q, ec),
    )


def _power(x: np.ndarray, k: int) -> np.ndarray:
    """x**k for a small integer k >= 1 by repeated squaring (NumPy's ** calls pow() for k > 2)."""
    out, base = None, x
    while k:
        if k & 1:
            out = base if out is None else out * base
        k >>= 1
        if k:
            base = base * base
    return out


def _spline_pieces(name: str) -> list[_Piece]:
    """B-spline kernels as sums of truncated powers (c - q)^k, unnormalised."""
    if name == "cubic-spline":  # Monaghan & Lattanzio M4, support 2h
        terms, k = [(2.0, 0.25), (1.0, -1.0)], 3
    elif name == "quintic-spline":  # Morris (1996) M6, support 3h
        terms, k = [(3.0, 1.0), (2.0, -6.0), (1.0, 15.0)], 5
    else:
        raise ValueError(f"unknown spline kernel {name!r}")
    pieces = []
    edges = sorted(c for c, _ in terms)
    lo = 0.0
    for hi in edges:
        active = tuple((c, a) for c, a in terms if c >= hi)
        # evaluated as Σ a (c - q)^k: relative accuracy is kept up to the support edge
        f = lambda q, t=active: sum(a * _power(c - q, k) for c, a in t)  # noqa: E731
        df = lambda q, t=active: sum(-k * a * _power(c - q, k - 1) for c, a in t)  # noqa: E731
        g = None
        if lo == 0.0:
            # f'(0) = 0: near q = 0, f'(q)/q is the polynomial of f' without its constant term.
            dpoly = sum((a * Polynomial([c, -1.0]) ** k for c, a in active), Polynomial([0.0])).deriv()
            assert abs(dpoly.coef[0]) < 1e-12 * np.abs(dpoly.coef).max()
            g = Polynomial(dpoly.coef[1:])
        pieces.append(_Piece(lo, hi, f, df, g))
        lo = hi
    return pieces


@lru_cache(maxsize=None)
def _legendre_nodes(order: int) -> tuple[np.ndarray, np.ndarray]:
    """NumPy's ``leggauss`` on [-1, 1], computed once an order (it solves an eigenproblem: the
    bisection for ρ, ``Kernel.radius_keeping_moment``, asked for it 61 times a run)."""
    x, wq = np.polynomial.legendre.leggauss(order)
    x.flags.writeable = wq.flags.writeable = False
    return x, wq


def gauss_legendre(a: float, b: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [a, b]."""
    x, wq = _legendre_nodes(order)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * wq


@dataclass(frozen=True)
class Kernel:
    """A normalised radial SPH kernel ``w(r)`` for smoothing length ``h`` in ``dim`` dimensions.

    ``support_radius`` is where the matrix cuts ``w`` (R = 2h for Wendland and the cubic spline,
    3h for the quintic spline, ``GAUSSIAN_TRUNCATION * h`` for the Gaussian).
    """

    name: str
    dim: int
    h: float
    _pieces: list = field(init=False, repr=False, compare=False)
    _alpha: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.name not in KERNEL_NAMES:
            raise ValueError(f"unknown kernel {self.name!r}; allowed: {', '.join(KERNEL_NAMES)}")
        if self.dim not in (1, 2, 3):
            raise ValueError(f"dimension must be 1, 2 or 3, not {self.dim!r}")
        if not self.h > 0:
            raise ValueError(f"smoothing length must be positive, not {self.h!r}")
        if self.name == "gaussian":
            pieces = []
            alpha = math.pi ** (-self.dim / 2.0)
        else:
            if self.name.startswith("wendland"):
                pieces = [_wendland_piece(self.name, self.dim)]
            else:
                pieces = _spline_pieces(self.name)
            integral = 0.0
            for piece in pieces:
                q, wq = gauss_legendre(piece.lo, piece.hi, 32)
                integral += np.sum(wq * q ** (self.dim - 1) * piece.f(q))
            alpha = 1.0 / (sphere_area(self.dim) * integral)
        object.__setattr__(self, "_pieces", pieces)
        object.__setattr__(self, "_alpha", alpha)

    # -- geometry ---------------------------------------------------------------------------
    @property
    def support_over_h(self) -> float:
        """R/h: where w is cut in the matrix."""
        if self.name == "gaussian":
            return GAUSSIAN_TRUNCATION
        return self._pieces[-1].hi

    @property
    def support_radius(self) -> float:
        """R = (R/h) h."""
        return self.support_over_h * self.h

    @property
    def normalisation(self) -> float:
        """alpha_d / h^d, so that w(r) = (alpha_d / h^d) f(r/h)."""
        return self._alpha / self.h**self.dim

    # -- values -------------------------------------------------------------------------------
    def _piecewise(self, r, which: str) -> np.ndarray:
        q = np.asarray(r, dtype=float) / self.h
        out = np.zeros_like(q)
        if self.name == "gaussian":
            e = np.exp(-q * q)
            inside = q < GAUSSIAN_TRUNCATION
            vals = {"w": e, "dw": -2.0 * q * e, "dw_over_r": -2.0 * e}[which]
            out[inside] = vals[inside]
            return out
        func = {"w": "f", "dw": "df", "dw_over_r": "g"}[which]
        if len(self._pieces) == 1:
            # one piece from 0 (Wendland): it vanishes at its end, so clip instead of masking
            piece = self._pieces[0]
            return getattr(piece, func)(np.minimum(q, piece.hi))
        for piece in self._pieces:
            sel = (q >= piece.lo) & (q < piece.hi)
            if np.any(sel):
                out[sel] = getattr(piece, func)(q[sel])
        return out

    def w(self, r, truncated: bool = True) -> np.ndarray:
        """w(r); ``truncated=False`` gives the Gaussian beyond its cut (the others have none)."""
        if not truncated and self.name == "gaussian":
            q = np.asarray(r, dtype=float) / self.h
            return self.normalisation * np.exp(-q * q)
        return self.normalisation * self._piecewise(r, "w")

    def dw(self, r) -> np.ndarray:
        """w'(r) = dw/dr."""
        return self.normalisation / self.h * self._piecewise(r, "dw")

    def dw_over_r(self, r, truncated: bool = True) -> np.ndarray:
        """w'(r)/r, finite at r = 0 (the kernel part of W_ab, Eq. (2)); ``truncated=False`` as
        for ``w``."""
        if not truncated and self.name == "gaussian":
            return -2.0 / self.h**2 * self.w(r, truncated=False)
        return self.normalisation / self.h**2 * self._piecewise(r, "dw_over_r")

    # -- moments ------------------------------------------------------------------------------
    def radial_nodes(self, order: int = 64, truncated: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Nodes r and weights so that ``∫_{R^d} f(|x|) dx ≈ Σ weights f(r)``.

        Piece-wise Gauss-Legendre of ``order`` points per polynomial piece (exact for the
        polynomial kernels).  The Gaussian is integrated to ``GAUSSIAN_INTEGRATION_RADIUS h``
        (untruncated kernel) unless ``truncated``.
        """
        if self.name == "gaussian":
            top = GAUSSIAN_TRUNCATION if truncated else GAUSSIAN_INTEGRATION_RADIUS
            edges = np.arange(0.0, top + 0.5, 1.0)
            edges[-1] = top
            bounds = list(zip(edges[:-1], edges[1:]))
        else:
            bounds = [(p.lo, p.hi) for p in self._pieces]
        rs, ws = [], []
        for lo, hi in bounds:
            q, wq = gauss_legendre(lo * self.h, hi * self.h, order)
            rs.append(q)
            ws.append(wq * sphere_area(self.dim) * q ** (self.dim - 1))
        return np.concatenate(rs), np.concatenate(ws)

    @cached_property
    def sigma2(self) -> float:
        """σ² = (1/d) ∫ r² w(r) dr, Eq. (26)."""
        if self.name == "gaussian":
            return 0.5 * self.h**2
        r, wt = self.radial_nodes()
        return float(np.sum(wt * r * r * self.w(r)) / self.dim)

    @cached_property
    def sigma(self) -> float:
        """σ = sqrt(σ²), Eq. (26)."""
        return math.sqrt(self.sigma2)

    @cached_property
    def F_inf(self) -> float:
        """F∞ = -2 σ² ∫ w'(r)/r dr, Eq. (33) (exactly 2 for the untruncated Gaussian)."""
        if self.name == "gaussian":
            return 2.0
        r, wt = self.radial_nodes()
        return float(-2.0 * self.sigma2 * np.sum(wt * self.dw_over_r(r)))

    def laplacian_moment_within(self, radius: float) -> float:
        """m(ρ) = -(1/d) ∫_{|x|<ρ} r w'(r) dx: the part of the pairs within ρ in the long-wave
        limit of Eq. (2)'s operator, whose whole is m(R) = ∫ w dx = 1 (by parts; the Gaussian's
        truncation loses a little).  Pairs beyond ρ carry 1 - m(ρ) of -L's action on smooth fields."""
        if self.name == "gaussian":
            bounds = [(0.0, GAUSSIAN_TRUNCATION)]
        else:
            bounds = [(p.lo, p.hi) for p in self._pieces]
        total = 0.0
        for lo, hi in bounds:
            hi = min(hi * self.h, radius)
            if hi <= lo * self.h:
                continue
            r, wq = gauss_legendre(lo * self.h, hi, 64)
            total += float(np.sum(wq * sphere_area(self.dim) * r ** self.dim * self.dw(r)))
        return -total / self.dim

    def radius_keeping_moment(self, kept: float) -> float:
        """The radius ρ within which the pairs carry the fraction ``kept`` of m(R)
        (``laplacian_moment_within``), by bisection."""
        if not 0.0 < kept < 1.0:
            raise ValueError(f"the kept fraction must lie in (0, 1), not {kept!r}")
        whole = self.laplacian_moment_within(self.support_radius)
        lo, hi = 0.0, self.support_radius
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.laplacian_moment_within(mid) < kept * whole else (lo, mid)
        return 0.5 * (lo + hi)

    def integral(self, truncated: bool = True) -> float:
        """∫_{R^d} w (1 for the polynomial kernels; the Gaussian's truncation loses 1e-3)."""
        r, wt = self.radial_nodes(truncated=truncated)
        return float(np.sum(wt * self.w(r, truncated=truncated)))


def make_kernel(name: str, dim: int, h_over_dr: float, spacing: float = 1.0) -> Kernel:
    """The kernel ``name`` in ``dim`` dimensions with h = h_over_dr * spacing."""
    return Kernel(name, int(dim), float(h_over_dr) * float(spacing))
