"""Error estimates of an extreme eigenvalue from Ritz values and residual norms (plain NumPy,
no solver): Kato–Temple with the nearest gap, Temple's inequality for a cluster
(docs/solvers.md, §1), and the rounding floor of a dense symmetric eigensolve (§2).
``solve/petsc/extremes.py`` certifies every SLEPc value with them; ``tests/test_error_bounds.py``
checks them against dense eigensolves."""
from __future__ import annotations

import math

import numpy as np

#: Values closer than this (relative) are one degenerate eigenvalue.
DEGENERATE = 1e-11
#: Absolute accuracy floor of an eigenvalue, in units of ε ‖A‖ (the matrix itself is only known to
#: about that: Weyl's bound for rounding of its entries; docs/solvers.md §2): the Lanczos run's floor
#: and a dense solve's bound.
ROUNDING_FLOOR = 256.0


def dense_error_bound(values) -> float:
    """The absolute error of every eigenvalue a backward-stable dense symmetric solver (LAPACK)
    returns: |λ̂ − λ| ≤ p(n) ε ‖A‖₂ (Weyl's inequality for the backward error), with ‖A‖₂ =
    max |λ̂| and p(n) = ``ROUNDING_FLOOR`` (docs/solvers.md §2)."""
    values = np.asarray(values, dtype=float)
    top = float(np.max(np.abs(values))) if values.size else 0.0
    return ROUNDING_FLOOR * np.finfo(float).eps * max(top, np.finfo(float).tiny)


def nearest_gap(values) -> float:
    """Distance from ``values[0]`` to the nearest of ``values[1:]`` that is not equal to it to
    rounding (an exactly degenerate copy, closer than ``DEGENERATE`` relative); inf if none."""
    theta = values[0] if len(values) else math.nan
    distances = np.abs(np.asarray(values[1:], dtype=float) - theta)
    distances = distances[distances > DEGENERATE * abs(theta)]
    return float(distances.min()) if len(distances) else math.inf


def kato_temple_estimate(values, rho: float) -> tuple[float, float]:
    """(error estimate, gap) of the extreme converged eigenvalue ``values[0]`` (converged values
    nearest the end first): ``min(ρ, ρ²/gap)`` with the gap to the nearest converged value not
    equal to it to rounding (an exactly degenerate copy).  ρ alone is rigorous (some eigenvalue
    is that close); ρ²/gap assumes no eigenvalue nearer than that neighbour was missed, which
    is why the nearest, not a farther one beyond a cluster, is taken: measured on a
    Taylor–Green snapshot, Krylov–Schur at a loose residual had converged three of the four
    values of the top cluster and missed the largest."""
    gap = nearest_gap(values)
    if not math.isfinite(gap):
        return float(rho), math.inf
    return float(min(rho, rho * rho / gap)), gap


def residual_meeting(target: float, gap: float) -> float:
    """The largest residual ρ whose estimate min(ρ, ρ²/gap) (``kato_temple_estimate``) is at most
    ``target``: max(target, sqrt(target · gap)), or ``target`` with no gap."""
    return max(target, math.sqrt(target * gap)) if math.isfinite(gap) else target


def residual_scale_for(target: float, rho: float, estimate: float, gap: float) -> float:
    """ρ'/ρ for a residual ρ' whose error estimate meets ``target``, from the residual ρ and its
    ``estimate``.  Below ρ the estimate is quadratic in it (ρ²/gap, or the cluster's Temple
    bound): sqrt(target/estimate).  At ρ itself (no gap, or ρ > gap: a crowded end) it is
    linear until ρ' reaches the gap: ρ' = ``residual_meeting(target, gap)``."""
    if rho <= 0.0 or estimate <= 0.0:
        return 1.0
    if estimate < rho:
        return math.sqrt(target / estimate)
    return residual_meeting(target, gap) / rho


def cluster_temple_estimate(values, residuals) -> tuple[float, float]:
    """(error estimate, gap) of ``values[0]``, the extreme of Ritz values θ_1 ≤ θ_2 ≤ … of one
    Rayleigh–Ritz step (for the top end pass −θ), whose Ritz vectors have the residual norms
    ``residuals`` ρ_j: Temple's inequality for a cluster (docs/solvers.md, §1),

        θ_1 − λ_1 ≤ S_m (μ − θ_1) / (g² − S_m),   S_m = Σ_{j≤m} ρ_j²,  g = μ − θ_m,

    for every split after m values with g > 0 and g² > S_m, μ = θ_{m+1} − ρ_{m+1} standing for λ_{m+1}
    (the assumption: no eigenvalue below it was missed); the least over m, and ρ_1 (rigorous).
    A near-degenerate cluster then costs nothing: the gap is the one past the whole cluster."""
    theta = np.asarray(values, dtype=float)
    rho = np.asarray(residuals, dtype=float)
    best, best_gap = float(rho[0]), math.inf
    sums = np.cumsum(rho * rho)
    for m in range(1, len(theta)):
        mu = theta[m] - rho[m]
        gap = mu - theta[m - 1]
        if gap > 0.0 and gap * gap > sums[m - 1]:
            bound = sums[m - 1] * (mu - theta[0]) / (gap * gap - sums[m - 1])
            if bound < best:
                best, best_gap = float(bound), float(gap)
    return best, best_gap
