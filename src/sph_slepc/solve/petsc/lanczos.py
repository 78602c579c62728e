"""Both ends of the spectrum of -L from one unrestarted Lanczos run on the distributed matrix.

The three-term recurrence ``β_j v_{j+1} = A v_j − α_j v_j − β_{j−1} v_{j−1}`` runs on PETSc
vectors with the null space projected out of every new vector and no reorthogonalisation (two
global reductions a step).  The extreme eigenvalues of the tridiagonal ``T_j`` (the Ritz values)
converge to λ_min and λ_max at once, and stay reliable without reorthogonalisation: the loss of
orthogonality only adds copies ("ghosts") of converged Ritz values (Paige 1976; Parlett, *The
Symmetric Eigenvalue Problem*, §13).  What the run stores per end:

* ``residual``: ``ρ = β_j |s_{j}|`` (last component of the unit eigenvector s of ``T_j``), the
  norm of ``A x − θ x`` for the Ritz vector x, without forming x;
* ``error_estimate``: ``min(ρ, ρ²/gap)`` (for a symmetric matrix some eigenvalue lies within ρ
  of θ; ρ²/gap is the Kato–Temple bound with the gap to the nearest other Ritz value that is not
  a copy of θ), never below the rounding floor ``ROUNDING_FLOOR · ε · ‖A‖``.

An end is converged when its relative error estimate is below ``tol`` and its Ritz value moved
by less than ``tol`` (relative) since the previous check.  When the floor keeps the estimate
above ``tol`` the run stops there and says so (``limited_by_rounding``): double precision cannot
deliver that accuracy (for λ_min the floor is about κ ε).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from petsc4py import PETSc
from scipy.linalg import eigh_tridiagonal

from ...particles import indexed_random
from ...theory.error_bounds import ROUNDING_FLOOR  # a Ritz value's floor, in units of ε ‖A‖
#: Ritz values computed at each end when checking convergence (the nearest non-copy neighbour
#: gives the gap).
RITZ_PER_END = 8


class LanczosError(RuntimeError):
    """The Lanczos run stopped without the accuracy asked for."""


@dataclass
class LanczosEnd:
    """One end of the spectrum as the Lanczos run left it."""

    name: str
    value: float
    residual: float
    error_estimate: float
    relative_error_estimate: float
    gap: float
    converged: bool
    limited_by_rounding: bool
    steps: int  # the step at which this end converged

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class LanczosRun:
    ends: dict  # name -> LanczosEnd
    steps: int  # matrix-vector products
    tol: float
    max_steps: int
    reason: str
    history: list = field(default_factory=list)  # (step, θ_min, θ_max, est_min, est_max)
    reductions: int = 0  # MPI reductions of the recurrence (mpi4py's, which PETSc's log does not count)


def _ritz(alpha: np.ndarray, beta: np.ndarray, end: str, k: int = RITZ_PER_END):
    """The ``k`` extreme Ritz values of T at ``end`` (nearest the end first) and the last
    components of their unit eigenvectors."""
    m = len(alpha)
    k = min(k, m)
    if m == 1:
        return alpha.copy(), np.ones(1)
    rng = (0, k - 1) if end == "smallest" else (m - k, m - 1)
    values, vectors = eigh_tridiagonal(alpha, beta[: m - 1], select="i", select_range=rng)
    last = vectors[-1, :]
    if end == "largest":
        values, last = values[::-1], last[::-1]
    return values, last


def _ritz_end(alpha, beta, end, beta_j, floor):
    """(θ, ρ, error estimate, gap) at ``end``, with as many Ritz values as it takes to pass the
    copies of θ that the loss of orthogonality makes."""
    k = RITZ_PER_END
    while True:
        values, last = _ritz(alpha, beta, end, k)
        theta, rho, err, gap = _end_estimate(values, last, beta_j, floor)
        if math.isfinite(gap) or k >= len(alpha):
            return theta, rho, err, gap
        k *= 4


def _end_estimate(values, last, beta_j, floor):
    """(θ, ρ, error estimate, gap) of the extreme Ritz value ``values[0]``."""
    theta, rho = values[0], abs(beta_j * last[0])
    copies = ROUNDING_FLOOR * floor + rho + np.abs(beta_j * last)
    others = np.abs(values[1:] - theta)
    others = others[others > copies[1:]]
    gap = float(others.min()) if len(others) else math.inf
    err = max(min(rho, rho * rho / gap), ROUNDING_FLOOR * floor)
    return float(theta), float(rho), float(err), gap


class _Recurrence:
    """The Lanczos recurrence on ``mat`` from a start vector, the null space projected out of
    every new vector; ``v`` is the current Lanczos vector v_j.  PETSc does the products; the
    vector updates work on the local arrays, with one MPI reduction for α_j and one for β_j and
    the null components."""

    def __init__(self, mat: PETSc.Mat, null_space, seed: int):
        start, end = mat.getOwnershipRange()
        self.mat, self.comm = mat, mat.getComm().tompi4py()
        self.null = [z.getArray(readonly=True) for z in null_space]
        self.v, self.w, self.v_prev = (mat.createVecRight() for _ in range(3))
        self._arrays = {id(x): x.getArray() for x in (self.v, self.w, self.v_prev)}
        v = self._arrays[id(self.v)]
        v[:] = indexed_random((seed, 0x1A2C), np.arange(start, end), lambda rng, m: rng.standard_normal(m))
        for z in self.null:
            v -= self._sum(v @ z) * z
        v /= math.sqrt(self._sum(v @ v))
        self._arrays[id(self.v_prev)][:] = 0.0
        self.beta = 0.0

    reductions = 0  # MPI reductions so far

    def _sum(self, local):
        if self.comm.size == 1:
            return local
        self.reductions += 1
        return self.comm.allreduce(local)

    def _sum_array(self, local: np.ndarray) -> np.ndarray:
        if self.comm.size == 1:
            return local
        self.reductions += 1
        out = np.empty_like(local)
        self.comm.Allreduce(local, out)
        return out

    def array(self, vec: PETSc.Vec) -> np.ndarray:
        return self._arrays[id(vec)]

    def step(self) -> tuple[float, float]:
        """(α_j, β_j); afterwards ``v`` is v_{j+1}."""
        self.mat.mult(self.v, self.w)
        v, w, v_prev = self.array(self.v), self.array(self.w), self.array(self.v_prev)
        alpha = float(self._sum_array(np.array([w @ v]))[0])
        w -= alpha * v
        if self.beta:
            w -= self.beta * v_prev
        # the null space is projected out of the updated vector (a component left in v_j or
        # v_{j-1} by rounding would grow: 0 is an extreme eigenvalue), in the same reduction as ‖w‖
        local = np.array([w @ w] + [w @ z for z in self.null])
        sums = self._sum_array(local)
        for c, z in zip(sums[1:], self.null):
            w -= c * z
        beta = math.sqrt(max(float(sums[0] - np.sum(sums[1:] ** 2)), 0.0))
        if beta:
            w /= beta
        self.v_prev, self.v, self.w = self.v, self.w, self.v_prev
        self.beta = beta
        return alpha, beta

    def destroy(self) -> None:
        for x in (self.v, self.w, self.v_prev):
            x.destroy()


def lanczos_extremes(
    mat: PETSc.Mat,
    null_space: list[PETSc.Vec],
    tol: float,
    ends: tuple[str, ...] = ("smallest", "largest"),
    max_steps: int = 50000,
    seed: int = 0,
    vectors: bool = False,
    progress=None,
):
    """λ_min (``'smallest'``, orthogonal to ``null_space``) and/or λ_max (``'largest'``) of the
    symmetric ``mat`` to the relative error ``tol``, as a LanczosRun (and, when ``vectors``, a
    dict of unit Ritz vectors, from a second pass of the same recurrence).  ``progress(step,
    estimate)`` (``solve/progress.py``) is told the largest relative error estimate of the ends
    not yet converged at every check.  Raises LanczosError after ``max_steps`` products."""
    n = mat.getSize()[0] - len(null_space)
    if n < 1:
        raise LanczosError(f"no eigenvalue left once {len(null_space)} null vectors are removed")
    names = {"smallest": "lambda_min", "largest": "lambda_max"}
    recurrence = _Recurrence(mat, null_space, seed)
    alphas, betas, history = [], [], []
    first_converged: dict[str, int] = {}
    previous: dict[str, float] = {}
    state: dict[str, LanczosEnd] = {}
    steps, next_check, reason = 0, 20, "max_steps"
    try:
        while steps < max_steps:
            alpha, beta = recurrence.step()
            alphas.append(alpha)
            betas.append(beta)
            steps += 1
            exhausted = beta == 0.0  # an invariant subspace: T_j holds its spectrum exactly (without
            # reorthogonalisation, n steps do not give the whole spectrum: only β = 0 proves it)
            if steps < next_check and not exhausted and steps < max_steps:
                continue
            next_check = steps + max(10, steps // 20)
            a, b = np.array(alphas), np.array(betas)
            floor = np.finfo(float).eps * abs(_ritz(a, b, "largest")[0][0])
            row, done = [steps], True
            for which in ends:
                theta, rho, err, gap = _ritz_end(a, b, which, 0.0 if exhausted else b[-1], floor)
                if exhausted:
                    err = ROUNDING_FLOOR * floor
                moved = abs(theta - previous.get(which, math.inf))
                previous[which] = theta
                scale = max(abs(theta), floor)
                settled = moved <= max(tol * scale, ROUNDING_FLOOR * floor)
                converged = exhausted or (err <= tol * scale and settled)
                limited = not converged and settled and err <= ROUNDING_FLOOR * floor * (1 + 1e-12)
                if (converged or limited) and which not in first_converged:
                    first_converged[which] = steps
                state[which] = LanczosEnd(
                    name=names[which], value=theta, residual=rho, error_estimate=err,
                    relative_error_estimate=err / scale, gap=gap, converged=converged or limited,
                    limited_by_rounding=limited, steps=first_converged.get(which, steps),
                )
                done = done and state[which].converged
                row += [theta, err / scale]
            history.append(tuple(row))
            if progress is not None and not done:
                progress(steps, max(e.relative_error_estimate for e in state.values() if not e.converged))
            if done:
                reason = "invariant subspace" if exhausted else "converged"
                break
    finally:
        recurrence.destroy()
    run = LanczosRun(ends={state[w].name: state[w] for w in ends if w in state}, steps=steps, tol=tol,
                     max_steps=max_steps, reason=reason, history=history, reductions=recurrence.reductions)
    if reason == "max_steps":
        worst = max(run.ends.values(), key=lambda e: e.relative_error_estimate) if run.ends else None
        what = f"{worst.name}: relative error estimate {worst.relative_error_estimate:.1e}" if worst else "nothing"
        raise LanczosError(f"Lanczos reached max_steps = {max_steps} products with {what} above tol {tol:g}")
    if not vectors:
        return run, {}
    return run, _ritz_vectors(mat, null_space, seed, np.array(alphas), np.array(betas), ends, names)


def _ritz_vectors(mat, null_space, seed, alphas, betas, ends, names):
    """Unit Ritz vectors x = Σ_j s_j v_j of the extreme Ritz values, by running the same
    recurrence again (the Lanczos vectors are not stored)."""
    m = len(alphas)
    coefficients = {}
    for which in ends:
        k = 0 if which == "smallest" else m - 1
        if m == 1:
            coefficients[which] = np.ones(1)
            continue
        _, s = eigh_tridiagonal(alphas, betas[: m - 1], select="i", select_range=(k, k))
        coefficients[which] = s[:, 0]
    out = {which: mat.createVecRight() for which in ends}
    for x in out.values():
        x.set(0.0)
    recurrence = _Recurrence(mat, null_space, seed)
    try:
        for j in range(m):
            for which, x in out.items():
                x.axpy(coefficients[which][j], recurrence.v)  # v_j
            if j + 1 < m:
                recurrence.step()
    finally:
        recurrence.destroy()
    result = {}
    for which, x in out.items():
        for z in null_space:
            x.axpy(-x.dot(z), z)
        x.normalize()
        result[names[which]] = x
    return result
