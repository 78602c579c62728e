"""The smallest eigenvalues of a symmetric matrix by a preconditioned Davidson method of our own:
each step adds t = K⁻¹ r, the preconditioner applied once to the residual of the first
unconverged Ritz pair, and restarts keep the lowest Ritz vectors and the previous step's one
(GD+1; Stathopoulos & Saad, ETNA 7, 1998).  K is a multigrid V-cycle of the unshifted matrix,
for which K⁻¹ r is preconditioned inverse iteration; SLEPc's GD applies K a second time in
every step, to the Ritz vector, for Olsen's projector (docs/solvers.md §3).  Converged pairs
stay in the basis (soft locking) and are tested again in every step."""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc
from slepc4py import SLEPc

from .eigen import EigenSolve, NotConvergedError, cluster_estimate_met, gap_following_tolerance

#: Steps before a solve without the wanted pairs is an error (``-lambda_min_eps_max_it``).
MAX_IT = 1000


def _dense(array: np.ndarray) -> PETSc.Mat:
    return PETSc.Mat().createDense(array.shape, array=np.asfortranarray(array), comm=PETSc.COMM_SELF)


def _fill_vector(like: PETSc.Vec) -> PETSc.Vec:
    """A fixed vector of global-index pseudo-noise (the same on any number of ranks): where the
    start or a step adds nothing new to the basis."""
    start, end = like.getOwnershipRange()
    index = np.arange(start, end, dtype=float)
    v = like.duplicate()
    v.setArray(np.sin(0.7548776662 * index + 1.3) + 0.5 * np.cos(1.9 * index * index % 6.283185307))
    return v


def pc_name(ksp: PETSc.KSP) -> str:
    """The type of ``ksp``'s preconditioner (a Python PC's context's ``name``: a reused hierarchy's own)."""
    pc = ksp.getPC()
    kind = pc.getType()
    if kind == PETSc.PC.Type.PYTHON:
        kind = getattr(pc.getPythonContext(), "name", kind)
    return kind


def davidson_smallest(mat: PETSc.Mat, ksp: PETSc.KSP, nev: int, residual_tol: float, deflation=(),
                      initial=(), ncv: int = 12, max_it: int = MAX_IT, loose_last: float | None = None,
                      error_wanted: float | None = None, space: list | None = None, name: str = "lambda_min",
                      progress=None, loose: list | None = None):
    """(EigenSolve, unit eigenvector) of the smallest eigenvalue of ``mat`` orthogonal to the
    ``deflation`` vectors, the ``nev`` lowest Ritz pairs converged to the relative residual
    ‖A y − θ y‖/|θ| ≤ ``residual_tol``, started from the span of ``initial`` (not consumed);
    ``ksp`` applies the preconditioner (set up by the first solve, reused by the others); the
    basis holds at most ``ncv`` vectors.  ``loose_last`` and ``error_wanted`` stop as
    ``eigen.solve_extreme``'s do (the last of the nev values is only the gap of the first's
    estimate; with ``error_wanted`` alone the residual tolerance follows the nearest gap; the
    rules themselves are ``eigen.cluster_estimate_met`` and ``eigen.gap_following_tolerance``).  The
    other converged Ritz vectors are appended to ``space`` if given, the loose last one (stopped by
    ``loose_last``) to ``loose`` if given (a warm start's, not a converged pair); ``progress(step, relative
    residual)`` (``solve/progress.py``) is told the first unconverged pair's every step.  Raises
    NotConvergedError after ``max_it`` steps."""
    comm = mat.getComm()
    n = mat.getSize()[0]
    room = n - len(deflation)
    nev = max(1, min(nev, room))
    ncv = min(room, max(8, 2 * nev + 2, ncv))
    keep = max(nev + 1, ncv // 2)
    template = mat.createVecRight()
    bases = []
    for size in (ncv, ncv, nev):
        bv = SLEPc.BV().create(comm)
        bv.setSizesFromVec(template, size)
        bv.setFromOptions()
        bases.append(bv)
    V, AV, R = bases  # the basis, its products, the residuals of the nev lowest Ritz pairs
    if deflation:
        V.insertConstraints(list(deflation))
    H = np.zeros((ncv, ncv))  # V' A V
    work, residual, correction = template.duplicate(), template.duplicate(), template.duplicate()
    k = 0
    products = applications = 0

    def append(vec) -> bool:
        """Orthonormalise ``vec`` against the constraints and the basis and add it with its product."""
        nonlocal k, products
        V.insertVec(k, vec)
        V.setActiveColumns(0, k + 1)
        norm, dependent = V.orthogonalizeColumn(k)
        if dependent or not norm > 0.0:
            return False
        V.scaleColumn(k, 1.0 / norm)
        column = V.getColumn(k)
        mat.mult(column, work)
        V.restoreColumn(k, column)
        products += 1
        AV.insertVec(k, work)
        column_h = np.asarray(V.dotVec(work))
        H[:k + 1, k] = column_h
        H[k, :k + 1] = column_h
        k += 1
        return True

    try:
        for v in initial:
            if k < ncv - 1:
                append(v)
        if k == 0:
            fill = _fill_vector(template)
            append(fill)
            fill.destroy()
        if k == 0:
            raise NotConvergedError(f"{name}: no start vector is left once the {len(deflation)} null "
                                    "vectors are removed")
        tol = residual_tol
        iterations, reason, previous = 0, None, None
        while True:
            theta, Y = np.linalg.eigh(0.5 * (H[:k, :k] + H[:k, :k].T))
            m = min(nev, k)
            for bv in (V, AV):
                bv.setActiveColumns(0, k)
            R.setActiveColumns(0, m)
            coefficients, scaled = _dense(Y[:, :m]), _dense(Y[:, :m] * theta[:m])
            R.mult(1.0, 0.0, AV, coefficients)
            R.mult(-1.0, 1.0, V, scaled)
            coefficients.destroy()
            scaled.destroy()
            gram = R.dot(R)
            rho = np.sqrt(np.maximum(gram.getDenseArray().diagonal(), 0.0))
            gram.destroy()
            relative = rho / np.maximum(np.abs(theta[:m]), np.finfo(float).tiny)
            if error_wanted is not None and loose_last is None:
                tol = gap_following_tolerance(theta, error_wanted, tol)
            unconverged = np.flatnonzero(relative > tol)
            n_converged = int(unconverged[0]) if len(unconverged) else m
            if n_converged >= nev:
                reason = "CONVERGED_TOL"
                break
            if loose_last is not None and nev >= 2 and n_converged >= nev - 1 and m == nev:
                if relative[nev - 1] <= loose_last or (
                        error_wanted is not None and cluster_estimate_met(theta[:nev], rho[:nev], error_wanted)):
                    reason = "CONVERGED_USER"
                    break
            if iterations >= max_it:
                raise NotConvergedError(
                    f"{name}: davidson did not converge (DIVERGED_ITS) after {iterations} iterations (tolerance "
                    f"{tol:g}, max_it {max_it}, {n_converged} of {nev} converged); raise -{name}_eps_max_it or "
                    f"-{name}_eps_ncv")
            iterations += 1
            target = n_converged if n_converged < m else m - 1
            if progress is not None:
                progress(iterations, float(relative[target]))
            column = R.getColumn(target)
            column.copy(residual)
            R.restoreColumn(target, column)
            ksp.solve(residual, correction)
            applications += 1
            current = Y[:, target].copy()
            if k == ncv:  # restart: the lowest Ritz vectors and the previous step's target (GD+1)
                kept = Y[:, :keep]
                if previous is not None:
                    old = np.zeros(k)
                    old[:len(previous)] = previous
                    for _ in range(2):
                        old -= kept @ (kept.T @ old)
                    if np.linalg.norm(old) > 1e-8:
                        kept = np.column_stack([kept, old / np.linalg.norm(old)])
                rotation = _dense(kept)
                V.multInPlace(rotation, 0, kept.shape[1])
                AV.multInPlace(rotation, 0, kept.shape[1])
                rotation.destroy()
                projected = kept.T @ H[:k, :k] @ kept
                H[:] = 0.0
                k = kept.shape[1]
                H[:k, :k] = projected
                current = np.zeros(k)
                current[target] = 1.0
            if not append(correction):  # nothing new in K⁻¹ r: a fixed vector instead
                fill = _fill_vector(template)
                ksp.solve(fill, correction)
                applications += 1
                fill.destroy()
                if not append(correction):
                    raise NotConvergedError(f"{name}: davidson stagnated: the preconditioned residual adds "
                                            f"nothing to the basis after {iterations} iterations")
            previous = current
        for bv in (V, AV):
            bv.setActiveColumns(0, k)
        x = template.duplicate()
        V.multVec(1.0, 0.0, x, Y[:, 0])
        x.scale(1.0 / x.norm())
        kept_pairs = n_converged if reason == "CONVERGED_USER" else nev
        if space is not None:
            for j in range(1, min(kept_pairs, k)):
                y = template.duplicate()
                V.multVec(1.0, 0.0, y, Y[:, j])
                space.append(y)
        solve = EigenSolve(
            name=name, value=float(theta[0]), method=f"davidson/{pc_name(ksp)}", which="smallest",
            tol=float(tol), max_it=int(max_it), iterations=int(iterations), converged_reason=reason,
            n_converged=int(kept_pairs), residual_norm=float(rho[0]), relative_residual=float(relative[0]),
            ncv=int(ncv), deflation_dim=len(deflation), matrix_size=int(n),
            converged_values=tuple(float(t) for t in theta[:kept_pairs]),
            matvecs=int(products), pc_applications=int(applications),
        )
        if reason == "CONVERGED_USER":
            solve.next_value = float(theta[nev - 1])
            solve.next_relative_residual = float(relative[nev - 1])
            if loose is not None:
                y = template.duplicate()
                V.multVec(1.0, 0.0, y, Y[:, nev - 1])
                loose.append(y)
        return solve, x
    finally:
        for obj in (*bases, template, work, residual, correction):
            obj.destroy()

