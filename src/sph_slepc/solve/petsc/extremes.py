"""λ_min and λ_max of -L to the relative error the user names, each by the method that is
cheapest where it is used, with an error estimate stored beside each value.

* ``lanczos`` (``solve/petsc/lanczos.py``): one unrestarted Lanczos run for every end that uses it,
  stopped on the error estimate of its Ritz values: the fewest matrix-vector products for the
  plateau at the top of a lattice's spectrum, and for both ends when κ is moderate.
* ``krylovschur``, ``gd-hypre``, ``gd-gamg`` (``solve/petsc/eigen.py``: SLEPc), ``davidson-hypre``,
  ``davidson-gamg`` (``solve/petsc/davidson.py``: the project's Davidson), for the ``nev`` eigenvalues nearest
  the end (for λ_min 2d + 1: the 2d-fold lowest shell of a periodic box, which disorder splits
  into a near-degenerate cluster that a single Ritz value cannot resolve, and one beyond it),
  stopped on the relative residual τ = sqrt(tol/(2 nev)) (the eigenvalue error of a symmetric
  matrix is about ‖r‖²/gap, and the gap at the bottom is about λ_min); the error is estimated
  by ``kato_temple_estimate`` (min(‖r‖, ‖r‖²/gap), the gap to the nearest other converged
  value); if that is above ``tol``
  the solve is repeated (up to ``RETRIES`` times, from its converged vectors) with τ lowered to match,
  and fails if it still misses.  The Davidson methods (preconditioned by BoomerAMG or GAMG, set
  up once for all the repeats) have iteration counts that hardly grow with N: davidson-hypre,
  one V-cycle a step where SLEPc's GD applies two, and fewer steps (docs/solvers.md §3), is the
  λ_min method for large κ.

A command-line ``-eps_type`` (plain, or prefixed ``-lambda_min_``/``-lambda_max_``) hands an
end to SLEPc whatever the case file says; every other ``-eps_*``/``-st_*``/... option reaches
the SLEPc solves only.
"""
from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass

import numpy as np
from petsc4py import PETSc

from ...theory.error_bounds import cluster_temple_estimate, dense_error_bound, kato_temple_estimate, residual_scale_for
from ..memory import release_freed_memory
from ..methods import DAVIDSON, OWN_DAVIDSON, SLEPC_COUNTERPART, SLEPC_OPTIONS
from ..progress import Progress
from .davidson import MAX_IT, davidson_smallest
from .eigen import NotConvergedError, merged_options, options_in_database, solve_extreme
from .lanczos import LanczosError, lanczos_extremes

WHICH = {"lambda_min": "smallest", "lambda_max": "largest"}
NAMES = {which: name for name, which in WHICH.items()}
#: Repeats of a SLEPc solve with a tighter residual (from its last vector) when the error
#: estimate misses the tolerance.
RETRIES = 4
#: Accuracy floor of a SLEPc eigenvalue in units of ε ‖A‖_∞ (orthogonalised bases: measured
#: errors of a few ε‖A‖; the Lanczos run's floor is ``lanczos.ROUNDING_FLOOR``).
SLEPC_FLOOR = 32.0
#: The last of a SLEPc solve's nev values is only the gap of the error estimate of the first:
#: the solve stops once the others have converged and its relative residual is below this
#: (``cluster_temple_estimate`` takes θ − ‖r‖ for the eigenvalue it stands for).
LOOSE_LAST = 0.05


class SolverOptionError(ValueError):
    """A command-line solver option that cannot be honoured (bad input: exit 2)."""


@dataclass
class Extreme:
    """One extreme eigenvalue, how it was found and how accurate it is."""

    name: str
    value: float
    method: str
    which: str
    tol: float  # the relative error asked for
    error_estimate: float
    relative_error_estimate: float
    limited_by_rounding: bool
    iterations: int  # Lanczos steps, SLEPc's outer iterations or the project's Davidson's steps (the last attempt's)
    matvecs: int  # matrix-vector products, all attempts (-1: not counted by SLEPc)
    max_it: int
    converged_reason: str
    n_converged: int
    residual_norm: float  # ‖A x − λ x‖, unit x (Lanczos without vectors: its estimate β_j|s_j|)
    relative_residual: float
    residual_tol: float  # SLEPc's relative residual tolerance (nan for Lanczos)
    gap: float  # distance to the nearest other eigenvalue estimate used for the error estimate
    ncv: int
    deflation_dim: int
    matrix_size: int
    seconds: float = math.nan  # this rank's wall time of the solve (a Lanczos run for both ends: all of it)
    attempts: int = 1  # solves run until the error estimate met tol (the first and its repeats)
    pc_matrix_radius: float = math.nan  # ρ of P_ρ, the preconditioner's matrix (nan: the operator itself)
    pc_matrix_nnz: int = -1  # its non-zeros (-1: the operator itself)
    pc_applications: int = -1  # preconditioner applications, all attempts (-1: not counted by SLEPc)
    own_reductions: int = 0  # MPI reductions outside PETSc (the Lanczos run's; PETSc's own are in its log)
    pc_age: int = -1  # snapshots since the λ_min preconditioner was built (0: for this one; -1: none carried)
    ritz_values: tuple = ()  # the converged vectors' Ritz values, nearest the end first (SLEPc and Davidson)
    reduced: bool = False  # λ_max of a series' snapshot solved for fewer values from fewer vectors (``ReducedStart``)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class ReducedStart:
    """A SLEPc end of a series' snapshot solved first for ``nev`` values from the ``initial``
    vectors (consumed), fewer than the solve's own: the previous snapshot's top two, where its top
    was separated (``solve/warm.py``, ``separated_top``).  ``refused(ritz_values)`` says why the
    result is not to be trusted ('' when it is); then the end is solved again as it would have
    been, from ``solve_extremes``' ``initial``."""

    nev: int
    initial: list
    refused: object  # callable: tuple of Ritz values -> str


def _user_picks_slepc(name: str, user: dict) -> bool:
    return "eps_type" in user or f"{name}_eps_type" in user


def solve_extremes(mat: PETSc.Mat, null_space: list, tol: float, methods: dict, ncv: dict,
                   user_options: dict | None = None, vectors: bool = False, max_steps: int = 100000,
                   nev: dict | None = None, log=None, initial: dict | None = None,
                   preconditioner_mat: PETSc.Mat | None = None, residual_bound: tuple = (),
                   progress_seconds: float | None = None, spaces: dict | None = None,
                   first_residual_tol: dict | None = None, preconditioner: PETSc.KSP | None = None,
                   kept_preconditioner: dict | None = None, reduced: dict | None = None):
    """{name: Extreme} for ``lambda_min`` and ``lambda_max`` (``methods[name]``: ``lanczos``,
    ``krylovschur``, ``gd-gamg``, ``gd-hypre``, ``davidson-hypre`` or ``davidson-gamg``) and
    {name: unit eigenvector} when ``vectors``.  Raises NotConvergedError (SLEPc's reason, or
    the Lanczos run's or the Davidson's) when the accuracy is not reached.  ``initial``
    ({name: [Vec]}, consumed) starts a SLEPc or Davidson solve from those vectors;
    ``preconditioner_mat`` (a matrix like ``mat``: P_ρ of ``laplacian.assemble_rows``; consumed,
    destroyed once λ_min is found) is what the λ_min solve's preconditioner is built from,
    instead of ``mat``.  The SLEPc ends named in ``residual_bound`` are certified by the residual
    alone (estimate ‖r‖, no ‖r‖²/gap: for sets whose top may hold near-degenerate values that the
    solve has not resolved, docs/solvers.md §3).  With ``progress_seconds``, the iterative solves
    print a progress line through ``log`` at most that often (``solve/progress.py``).  With
    ``spaces`` (a dict) each SLEPc or Davidson end leaves there its converged Ritz vectors, nearest
    the end first (the caller destroys them: what a warm start of the next snapshot is made of,
    ``solve/warm.py``); ``first_residual_tol`` ({name: relative residual}) starts an end's repeats
    at that tolerance when it is tighter than sqrt(tol/(2 nev)) (the one a previous snapshot's
    solve ended with: the repeats it took are not taken again; the estimate still decides).
    ``preconditioner`` (a set-up KSP, not consumed: a previous snapshot's hierarchy,
    ``solve/petsc/reuse.py``) is the project's Davidson λ_min solve's instead of one built from
    ``preconditioner_mat``; with ``kept_preconditioner`` (a dict) the one λ_min built is left there
    (``lambda_min``; the caller destroys it) instead of destroyed.  ``reduced`` ({name:
    ReducedStart}, consumed) solves a SLEPc end first for fewer values from fewer vectors, and
    again as it would have been when that result is refused."""
    user = dict(user_options or {})
    log = log or (lambda message: None)
    initial = dict(initial or {})
    reduced = dict(reduced or {})
    n = mat.getSize()[0]
    room = n - len(null_space)
    if room < 1:
        raise NotConvergedError(f"no eigenvalue left once {len(null_space)} null vectors are removed "
                                "(no particle has a neighbour within the support)")
    if room < 2 * max((nev or {}).values(), default=5) + 2:
        t0 = time.perf_counter()
        for v in (v for vs in [*initial.values(), *(r.initial for r in reduced.values())] for v in vs):
            v.destroy()
        out, vecs = _dense_extremes(mat, null_space, tol, vectors)
        for extreme in out.values():
            extreme.seconds = time.perf_counter() - t0
        return out, vecs
    methods = {name: (("krylovschur" if m == "lanczos" else SLEPC_COUNTERPART.get(m, m))
                      if _user_picks_slepc(name, user) else m) for name, m in methods.items()}
    out, vecs = {}, {}
    lanczos_ends = tuple(WHICH[name] for name in ("lambda_min", "lambda_max") if methods[name] == "lanczos")
    if lanczos_ends:
        t0 = time.perf_counter()
        try:
            progress = Progress(log, " and ".join(NAMES[w] for w in lanczos_ends), "lanczos", tol, progress_seconds)
            with _log_stage("lambda_max" if lanczos_ends == ("largest",) else "lanczos"):
                run, lanczos_vectors = lanczos_extremes(mat, null_space, tol, lanczos_ends, max_steps=max_steps,
                                                        vectors=vectors, progress=progress)
        except LanczosError as exc:
            raise NotConvergedError(str(exc)) from None
        for name, end in run.ends.items():
            residual = end.residual
            if name in lanczos_vectors:  # the true residual of the Ritz vector
                residual = _residual(mat, lanczos_vectors[name], end.value)
            out[name] = Extreme(
                name=name, value=end.value, method="lanczos", which=WHICH[name], tol=tol,
                error_estimate=end.error_estimate, relative_error_estimate=end.relative_error_estimate,
                limited_by_rounding=end.limited_by_rounding, iterations=end.steps, matvecs=run.steps,
                max_it=max_steps, converged_reason="LIMITED_BY_ROUNDING" if end.limited_by_rounding
                else "CONVERGED_ERROR_ESTIMATE", n_converged=1, residual_norm=residual,
                relative_residual=residual / abs(end.value) if end.value else math.inf,
                residual_tol=math.nan, gap=end.gap, ncv=run.steps, deflation_dim=len(null_space),
                matrix_size=mat.getSize()[0], seconds=time.perf_counter() - t0, own_reductions=run.reductions,
            )
        vecs.update(lanczos_vectors)
    for name in ("lambda_min", "lambda_max"):
        if name == "lambda_max" and preconditioner_mat is not None:  # before λ_max's basis exists
            preconditioner_mat.destroy()
        first = reduced.pop(name, None)
        if first is not None and methods[name] not in SLEPC_OPTIONS:  # a SLEPc end's only
            for v in first.initial:
                v.destroy()
            first = None
        if methods[name] == "lanczos":
            for v in initial.pop(name, []):
                v.destroy()
            continue
        wanted = (nev or {}).get(name, 5 if name == "lambda_min" else 2)
        t0 = time.perf_counter()

        def certified(n_values, start, space, name=name):
            return _certified_extreme(mat, name, methods[name], tol, null_space, ncv[name], n_values,
                                      user, log, start, preconditioner_mat if name == "lambda_min" else None,
                                      trust_gap=name not in residual_bound,
                                      progress_seconds=progress_seconds, space=space,
                                      first_tol=(first_residual_tol or {}).get(name),
                                      ksp=preconditioner if name == "lambda_min" else None,
                                      keep=kept_preconditioner if name == "lambda_min" else None)

        space = None if spaces is None else []
        with _log_stage(name):
            if first is not None:
                try:
                    out[name], vector = certified(first.nev, first.initial, space)
                    why = first.refused(out[name].ritz_values)
                except NotConvergedError as exc:
                    vector, why = None, str(exc)
                if not why:
                    out[name].reduced = True
                    for v in initial.pop(name, []):
                        v.destroy()
                else:
                    log(f"  {name}: the {first.nev} values from the previous snapshot's vectors are not kept: "
                        f"{why}; solved again for {wanted}")
                    for v in ([vector] if vector is not None else []) + (space or []):
                        v.destroy()
                    space = None if spaces is None else []
                    first = None
            if first is None:
                out[name], vector = certified(wanted, initial.pop(name, []), space)
        out[name].seconds = time.perf_counter() - t0
        if spaces is not None:
            spaces[name] = [vector.copy(), *space]
        if vectors:
            vecs[name] = vector
        else:
            vector.destroy()
    return out, vecs


@contextmanager
def _log_stage(name: str):
    """PETSc's log stage ``name`` (nested in the pipeline's ``extremes``) while the block runs:
    ``-log_view`` gives each solve's products, messages and reductions apart."""
    stage = PETSc.Log.Stage(name)
    stage.push()
    try:
        yield
    finally:
        stage.pop()


def ritz_pairs(mat, vectors, which: str):
    """Rayleigh–Ritz of ``mat`` on the span of ``vectors`` (destroyed): (θ nearest the end
    first, the unit Ritz vectors in that order, their residual norms ‖A y − θ y‖)."""
    import scipy.linalg

    products = []
    for y in vectors:
        z = y.duplicate()
        mat.mult(y, z)
        products.append(z)
    m = len(vectors)
    gram = np.array([[vectors[i].dot(products[j]) for j in range(m)] for i in range(m)])
    metric = np.array([[vectors[i].dot(vectors[j]) for j in range(m)] for i in range(m)])
    theta, coefficients = scipy.linalg.eigh(0.5 * (gram + gram.T), 0.5 * (metric + metric.T))
    order = np.arange(m) if which == "smallest" else np.arange(m)[::-1]
    ritz, residuals = [], []
    for k in order:
        y = vectors[0].duplicate()
        y.set(0.0)
        y.maxpy(coefficients[:, k], vectors)
        r = vectors[0].duplicate()
        r.set(0.0)
        r.maxpy(coefficients[:, k], products)
        r.axpy(-theta[k], y)
        norm = y.norm()
        y.scale(1.0 / norm)
        residuals.append(r.norm() / norm)
        r.destroy()
        ritz.append(y)
    for v in [*vectors, *products]:
        v.destroy()
    return theta[order], ritz, np.array(residuals)


def _dense_extremes(mat, null_space, tol, vectors):
    """Both ends by LAPACK on the gathered matrix, for matrices too small for a Krylov space of
    the size the iterative solves ask for (the null space is its k smallest eigenvalues)."""
    from .matrix import gather_dense

    comm = mat.getComm().tompi4py()
    dense = gather_dense(mat)
    k = len(null_space)
    if comm.rank == 0:
        values, modes = np.linalg.eigh(dense)
        values, modes = values[k:], modes[:, k:]
    else:
        values, modes = None, None
    values = comm.bcast(values, root=0)
    modes = comm.bcast(modes if vectors else None, root=0)
    floor = dense_error_bound(values)
    out, vecs = {}, {}
    start, end = mat.getOwnershipRange()
    for name, index in (("lambda_min", 0), ("lambda_max", len(values) - 1)):
        value = float(values[index])
        out[name] = Extreme(
            name=name, value=value, method="dense/lapack", which=WHICH[name], tol=tol,
            error_estimate=floor, relative_error_estimate=floor / abs(value), limited_by_rounding=floor > tol * abs(value),
            iterations=1, matvecs=0, max_it=1, converged_reason="DENSE", n_converged=len(values),
            residual_norm=floor, relative_residual=floor / abs(value), residual_tol=math.nan,
            gap=float(abs(values[1] - values[0])) if len(values) > 1 else math.inf, ncv=0,
            deflation_dim=len(null_space), matrix_size=mat.getSize()[0],
        )
        if vectors:
            x = mat.createVecRight()
            x.setArray(modes[start:end, index])
            vecs[name] = x
    return out, vecs


def _residual(mat, x, value) -> float:
    r = x.duplicate()
    mat.mult(x, r)
    r.axpy(-value, x)
    norm = r.norm()
    r.destroy()
    return float(norm)


def _certified_extreme(mat, name, method, tol, null_space, ncv, nev, user, log, initial=(), pmat=None, trust_gap=True,
                       progress_seconds=None, space=None, first_tol=None, ksp=None, keep=None):
    """One solve (SLEPc's, or the project's Davidson) to the relative error ``tol``: the ``nev``
    eigenvalues nearest the end (enough to hold the near-degenerate cluster that a lattice's
    lowest shell becomes under disorder), residual tolerance sqrt(tol/(2 nev)), the error
    estimate of ``kato_temple_estimate``, and repeats with a tighter residual while it misses ``tol``; the
    preconditioner (gd-*, davidson-*), built from ``pmat`` if given, is set up once for all the
    repeats.  Without ``trust_gap`` the estimate is the residual ‖r‖ itself and the residual
    tolerance starts at ``tol``; ``first_tol``, if tighter, is where it starts instead.  The
    other converged Ritz vectors are appended to ``space`` if given (else destroyed).  A set-up
    ``ksp`` given (the project's Davidson only) is its preconditioner instead (not destroyed); with
    ``keep`` (a dict) the one built here is left there under ``name``."""
    # A is known to about ε‖A‖ (‖A‖ ≤ its ∞-norm): no eigenvalue is found more accurately, and no
    # residual below a few ε‖A‖ is reached
    floor = SLEPC_FLOOR * np.finfo(float).eps * mat.norm(PETSc.NormType.INFINITY)
    residual_tol = max(math.sqrt(tol / (2.0 * nev)) if trust_gap else tol, 1e-15)
    if first_tol is not None and np.isfinite(first_tol):
        residual_tol = max(min(residual_tol, float(first_tol)), 1e-15)
    for key in (f"{name}_eps_tol", "eps_tol"):
        if key in user:
            try:
                asked = float(user[key])
            except ValueError:
                break  # PETSc itself names a value that is not a number
            if asked < 4.0 * np.finfo(float).eps:
                raise SolverOptionError(
                    f"-{key} {user[key]}: a relative residual below 4 ε = {4 * np.finfo(float).eps:.1e} cannot be "
                    "reached in double precision (solve.tol names the eigenvalue error wanted instead)")
            break
    deflation = null_space if name == "lambda_min" else []
    given = ksp if method in OWN_DAVIDSON else None
    ksp = given or PETSc.KSP().create(comm=mat.getComm())  # one preconditioner set-up for every attempt
    handed_on = False
    try:
        if method in OWN_DAVIDSON:
            own = _own_davidson_settings(mat, name, method, ncv, nev, user, ksp, pmat, set_up=given is not None)
            options, nev = {}, own["nev"]
        else:
            own = None
            options = dict(SLEPC_OPTIONS.get(method, {"eps_type": "krylovschur"}))
            options["ncv"] = ncv
        found = _repeat_until_certified(mat, name, tol, floor, residual_tol, deflation, options, nev, user, log, ksp,
                                        list(initial), pmat, trust_gap, own, progress_seconds, space)
        if keep is not None and own is not None and given is None:
            keep[name], handed_on = ksp, True
        return found
    finally:
        if given is None and not handed_on:
            ksp.destroy()


def _option(user: dict, name: str, key: str, kind, default):
    """The prefixed or plain command-line option ``key`` (``-lambda_min_eps_nev``, ``-eps_nev``) as
    ``kind``, else ``default``; SolverOptionError if it is not one."""
    for full in (f"{name}_{key}", key):
        if full in user:
            try:
                value = kind(user[full])
            except ValueError:
                what = "an integer" if kind is int else "a number"
                raise SolverOptionError(f"-{full} {user[full]}: not {what}") from None
            if value <= 0:
                raise SolverOptionError(f"-{full} {user[full]}: must be positive")
            return value
    return default


def _own_davidson_settings(mat, name, method, ncv, nev, user, ksp, pmat, set_up=False) -> dict:
    """The basis sizes, step limit and residual tolerance of ``solve/petsc/davidson.py``'s solve (the
    case's, or the command line's ``-eps_nev``, ``-eps_ncv``, ``-eps_max_it``, ``-eps_tol``; None:
    the tolerance the caller derives from ``tol``), and its preconditioner: ``ksp`` with the
    prefix ``{name}_st_`` (as a SLEPc solve's), the method's options below the user's, built from
    ``pmat`` (else ``mat``) and set up before the basis is allocated (its transients given back);
    with ``set_up`` ``ksp`` is used as it is."""
    settings = {"nev": _option(user, name, "eps_nev", int, nev), "ncv": _option(user, name, "eps_ncv", int, ncv),
                "max_it": _option(user, name, "eps_max_it", int, MAX_IT),
                "residual_tol": _option(user, name, "eps_tol", float, None)}
    if set_up:
        return settings
    ksp.setOptionsPrefix(f"{name}_st_")
    with options_in_database(merged_options(f"{name}_", OWN_DAVIDSON[method], user)):
        ksp.setFromOptions()
    ksp.setOperators(mat, mat if pmat is None else pmat)
    ksp.setUp()
    release_freed_memory()
    return settings


def _repeat_until_certified(mat, name, tol, floor, residual_tol, deflation, options, nev, user, log, ksp, initial,
                            pmat=None, trust_gap=True, own=None, progress_seconds=None, space=None):
    """The attempts of ``_certified_extreme``, the first started from ``initial`` (consumed), each
    other from the last one's converged vectors, all sharing the linear solver ``ksp`` (an AMG
    hierarchy is built by the first attempt only); by ``solve/petsc/davidson.py`` with the settings
    ``own`` if given, else by SLEPc with ``options``."""
    # The cluster's estimate (and the loose last value) only where the search space holds the
    # whole split shell from the start: a Davidson λ_min solve started from the box's lowest
    # modes.  A Krylov method starts from one vector: Krylov–Schur for λ_min of a jittered 2-D
    # N = 40 000 set converged three members of the lowest shell and one of the next, and the
    # cluster's estimate, trusting that nothing was missed, said 1.6e-7 of an error of 6.2e-7;
    # at the top it converged four of a Taylor–Green snapshot's cluster and missed the largest.
    eps_type = merged_options(f"{name}_", options, user).get(f"{name}_eps_type")
    whole_shell = name == "lambda_min" and bool(initial) and (own is not None or eps_type in DAVIDSON)
    user_tol = f"{name}_eps_tol" in user or "eps_tol" in user
    if own is not None and own["residual_tol"] is not None:
        residual_tol = own["residual_tol"]
    x, others, loose = None, [], []
    matvecs = applications = 0
    for attempt in range(RETRIES + 1):
        start, others = ([x] + others if x is not None else initial), []
        for y in loose:  # only the last attempt's loose last vector is kept
            y.destroy()
        loose = []
        stops = {"loose_last": LOOSE_LAST if whole_shell else None,
                 "error_wanted": None if user_tol or not trust_gap else tol}
        progress = Progress(log, name, "davidson" if own is not None else options.get("eps_type", "slepc"),
                            residual_tol, progress_seconds, what="relative residual")
        if own is not None:
            solve, x = davidson_smallest(mat, ksp, own["nev"], residual_tol, deflation, start, ncv=own["ncv"],
                                         max_it=own["max_it"], space=others, name=name, progress=progress,
                                         loose=loose if space is not None else None, **stops)
            matvecs += solve.matvecs + 1 + len(others)  # and the Rayleigh–Ritz below
            applications += solve.pc_applications
        else:
            solve, x = solve_extreme(mat, name, WHICH[name], residual_tol, deflation,
                                     case_options={**options, "nev": nev}, user_options=user,
                                     return_vector=True, initial=start, space=others, ksp=ksp,
                                     preconditioner_mat=pmat, progress=progress, **stops)
        for y in start:
            y.destroy()
        # the converged vectors' own Rayleigh–Ritz: the value, its vector and every residual
        theta, ritz, residuals = ritz_pairs(mat, [x, *others], WHICH[name])
        x, others = ritz[0], ritz[1:]
        value, rho = float(theta[0]), float(residuals[0])
        single, gap = kato_temple_estimate(theta, rho) if trust_gap else (rho, math.inf)
        if whole_shell:
            if np.isfinite(solve.next_value):  # the gap's value, converged loosely
                theta = np.r_[theta, solve.next_value]
                residuals = np.r_[residuals, solve.next_relative_residual * abs(solve.next_value)]
            cluster, cluster_gap = cluster_temple_estimate(theta, residuals)
            if cluster < single:
                single, gap = cluster, cluster_gap
        estimate = max(single, floor)
        target = max(tol * abs(value), floor)
        log(f"  {name}: {solve.method}, {solve.n_converged} converged, residual tol {solve.tol:.1e}: "
            f"{value:.12g}, relative error estimate {estimate / abs(value):.1e} "
            f"({solve.iterations} it)")
        if user_tol:
            if estimate > tol * abs(value):
                log(f"  warning: {name}: with the command line's -eps_tol its error estimate "
                    f"{estimate / abs(value):.1e} is above solve.tol {tol:g}")
            break
        if estimate <= target:
            break
        if attempt == RETRIES or residual_tol <= 1e-15:
            for y in [x, *others, *loose]:
                y.destroy()
            raise NotConvergedError(
                f"{name}: {solve.method} reached the relative residual {rho / abs(value):.1e} but its "
                f"error estimate {estimate / abs(value):.1e} is still above tol {tol:g} (the eigenvalues "
                f"near it are not resolved); raise -{name}_eps_nev or loosen solve.tol"
            )
        residual_tol = min(residual_tol, solve.tol)  # where the solve's own tightening left it
        # the residual that would meet tol with this estimate, with a margin
        scale = residual_scale_for(tol * abs(value), rho, estimate, gap)
        residual_tol = max(residual_tol * min(0.5 * scale, 0.25), 4.0 * floor / SLEPC_FLOOR / abs(value), 1e-15)
    if space is not None:  # and the loose last vector of a Davidson solve, past the converged ones
        space.extend([*others, *loose])
    else:
        for y in [*others, *loose]:
            y.destroy()
    relative = estimate / abs(value) if value else math.inf
    extreme = Extreme(
        name=name, value=value, method=solve.method, which=solve.which, tol=tol,
        error_estimate=float(estimate), relative_error_estimate=float(relative),
        limited_by_rounding=bool(floor > tol * abs(value)), iterations=solve.iterations,
        matvecs=matvecs if own is not None else -1, pc_applications=applications if own is not None else -1,
        max_it=solve.max_it,
        converged_reason="LIMITED_BY_ROUNDING" if floor > tol * abs(value) else solve.converged_reason, n_converged=solve.n_converged,
        residual_norm=rho, relative_residual=rho / abs(value) if value else math.inf, residual_tol=solve.tol,
        gap=float(gap), ncv=solve.ncv, deflation_dim=solve.deflation_dim, matrix_size=solve.matrix_size,
        attempts=attempt + 1, ritz_values=tuple(float(t) for t in theta),
    )
    return extreme, x
