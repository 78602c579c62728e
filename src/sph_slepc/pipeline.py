"""The main job as its list of stages: a validated case -> the rows of -L -> a distributed PETSc
matrix -> certified extremes (and the spectrum, its density, the preconditioner study) -> Results.

``run_case(case, comm)`` is collective over ``comm``; it never touches ``COMM_WORLD``.  Each
stage is a function of the run's state (``_Run``), timed, and listed in ``STAGES`` with the
condition under which a case needs it; the stages a case does not need are named in one line.
The numerics live in their stages' packages and the policy (which method, how many eigenvalues)
with the methods (``solve/methods.py``): this module only wires them.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc
from slepc4py import SLEPc

from .config import Case, CaseError, check_nonsymmetric
from .kernels import make_kernel
from .operator.laplacian import LocalRows, rows_of_range, smallest_kept_diagonal
from .operator.surface import surface_mask
from .operator.walls import coupled_walls, wall_rows_of_range, wall_set
from .output.results import Results
from .particles import ownership_range
from .solve.memory import release_freed_memory
from .solve.methods import (
    DAVIDSON,
    MIN_KEPT_DIAGONAL,
    OWN_DAVIDSON,
    PRECONDITIONED,
    STARTED_FROM_BOX_MODES,
    is_symmetric,
    lambda_max_method,
    lambda_max_nev,
    lambda_min_method,
    lambda_min_ncv,
    lambda_min_nev,
    preconditioner_radius,
)
from .solve.petsc.components import connected_components, weakest_groups
from .solve.petsc.conditioning import study_gmres, study_preconditioners
from .solve.petsc.eigen import NotConvergedError, full_spectrum
from .solve.petsc.extremes import ReducedStart, solve_extremes
from .solve.petsc.reuse import CarriedPreconditioner, permutation_to_previous, permuted_ksp
from .solve.petsc.matrix import constant_vector, create_matrix, indicator_vectors, reduced_matrix
from .solve.petsc.spectrum import gershgorin_upper, kpm_density
from .solve.petsc.starts import box_faces, box_of_unknowns, rayleigh_residual, starting_modes
from .solve.progress import PROGRESS_SECONDS
from .solve.warm import (
    MAX_MEAN_DISPLACEMENT,
    Carried,
    Mapping,
    extrapolated,
    fields_of,
    mean_displacement,
    previous_index,
    residual_weighted,
    separated_top,
    start_vectors,
    top_left_separated,
)
from .theory.error_bounds import ROUNDING_FLOOR, dense_error_bound


#: A user's matrix is taken as symmetric when ‖A − Aᵀ‖_F ≤ this × ‖A‖_F.
SYMMETRY_RTOL = 1e-13


class Reporter:
    """Prints on rank 0 only."""

    def __init__(self, comm: MPI.Comm, quiet: bool = False):
        self.comm, self.quiet = comm, quiet

    def __call__(self, message: str) -> None:
        if not self.quiet and self.comm.rank == 0:
            print(message, flush=True)


@dataclass
class _Run:
    """What the stages hand on to each other; every array is this rank's share."""

    case: Case
    comm: MPI.Comm
    options: dict
    say: Reporter
    kernel: object
    progress_seconds: float | None
    start: int = 0
    end: int = 0
    timings: dict = field(default_factory=dict)
    surface: np.ndarray | None = None  # own particles with p = 0 (Dirichlet)
    n_surface: int = 0
    method: str = ""  # λ_min's, with why
    why: str = ""
    radius: float | None = None  # ρ of P_ρ, or None
    rows: LocalRows | None = None  # freed (None) once a reduction has copied the matrix
    null_weights: np.ndarray | None = None  # V_a^½ of the own rows (per-particle volumes), else None
    nnz: int = 0
    pc_nnz: int = -1
    n_components: int = 1
    labels: np.ndarray | None = None
    strong_labels: np.ndarray | None = None  # own rows' groups of the strong links (sets that are not lattices)
    weak_groups: list | None = None  # groups (arrays of those labels) hanging on by the weakest links
    mat: PETSc.Mat | None = None
    pc_mat: PETSc.Mat | None = None
    null_space: list = field(default_factory=list)
    operator: PETSc.Mat | None = None  # -L, or -L without the removed rows and columns
    deflation: list = field(default_factory=list)  # the operator's null vectors
    removed: np.ndarray | None = None  # own particles whose rows and columns were removed
    vectors: dict = field(default_factory=dict)  # name -> eigenvector
    left_null: list = field(default_factory=list)  # a non-symmetric operator's left null vectors
    n_walls: int = -1  # extrapolated walls: the wall particles (-1: none counted)
    n_walls_used: int = -1  # those with a fluid particle within their support
    ghosts: list = field(default_factory=list)  # per rank: the ghost entries a product of -L receives
    results: Results | None = None
    warm: Carried | None = None  # what the previous snapshot's run handed on (None: a cold run)
    carry: bool = False  # hand this run's state on (results.carried)
    starts: dict = field(default_factory=dict)  # name -> the warm start at the own kept rows, (n, k)
    earlier_starts: dict = field(default_factory=dict)  # name -> the snapshot before the previous one's, (n, k)
    mapping_said: str = ""
    spaces: dict | None = None  # name -> the converged Ritz vectors, when carried
    reused: PETSc.KSP | None = None  # the previous snapshot's λ_min hierarchy, permuted to this one's rows
    reused_from: CarriedPreconditioner | None = None
    to_previous: np.ndarray | None = None  # each operator row's row in the reused hierarchy
    kept_pc: dict = field(default_factory=dict)  # the λ_min preconditioner built here, when carried
    pc_said: str = ""
    all_by_identity: bool = False  # every particle of the warm start matched by identity
    moved: float = 0.0  # the particles' mean displacement since the previous snapshot, in δr
    warm_started: int = 0  # the solves started from the previous snapshot's vectors (1), and the one before's (2)

    @property
    def symmetric(self) -> bool:
        return is_symmetric(self.particles)

    @property
    def particles(self):
        return self.case.particles

    @property
    def own_positions(self) -> np.ndarray:
        return self.particles.positions(np.arange(self.start, self.end))

    @property
    def kept_rows(self) -> np.ndarray:
        """The own particles whose rows the operator has (global indices)."""
        own = np.arange(self.start, self.end)
        return own if self.removed is None else own[~self.removed]

    @property
    def unknowns(self) -> np.ndarray:
        """Positions of the operator's own rows."""
        return self.particles.positions(self.kept_rows)

    @property
    def kept_weights(self) -> np.ndarray | None:
        """V^½ of the operator's own rows (per-particle volumes), else None."""
        w = self.null_weights
        if w is None:
            return None
        return w if self.removed is None else w[~self.removed]

    def timed(self, stage: str, function) -> None:
        """``function(self)`` timed (slowest rank) and logged as PETSc's log stage ``stage``, so
        that ``-log_view`` (and ``PETSc.Log``) give its products, messages and reductions."""
        log_stage = PETSc.Log.Stage(stage)
        log_stage.push()
        t0 = time.perf_counter()
        try:
            function(self)
        finally:
            log_stage.pop()
        self.timings[stage] = self.comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)


def _gather(comm: MPI.Comm, local: np.ndarray) -> np.ndarray | None:
    parts = comm.gather(local, root=0)
    return np.concatenate(parts) if comm.rank == 0 else None


# -- the stages --------------------------------------------------------------------------------
def _free_surface(run: _Run) -> None:
    """The Dirichlet particles (p = 0), before the heavy work: a set without them is bad input."""
    case, n_global = run.case, run.particles.n_particles
    run.surface = surface_mask(run.particles, case.surface, run.kernel, run.start, run.end)
    run.n_surface = run.comm.allreduce(int(run.surface.sum()), op=MPI.SUM)
    rule = case.surface.rule(run.particles.dim)
    if run.n_surface == n_global:
        raise CaseError(f"{case.path}: particles.surface_criterion: all {n_global} particles are on the free "
                        f"surface by {rule}: with p = 0 on them nothing is left to solve")
    if run.n_surface == 0:
        raise CaseError(f"{case.path}: particles.surface_criterion: no particle is on the free surface "
                        f"by {rule}, so Dirichlet changes nothing (raise the threshold, or use neumann)")


def _read_matrix(run: _Run) -> None:
    """A user's matrix (``kind: matrix``): read, its symmetry and its right null space found
    (``solve/petsc/matrix_files.py``); it is the operator, as it is."""
    from .particles import ParticleFileError
    from .solve.petsc.matrix_files import null_space_of, read_matrix

    p, comm = run.particles, run.comm
    try:
        run.mat = read_matrix(p.path, comm, p.file_format)
        run.null_space, described = null_space_of(run.mat, p.null_space, p.null_space_path)
    except ParticleFileError as exc:
        raise CaseError(f"{run.case.path}: particles.{getattr(exc, 'key', 'path')}: {exc}") from None
    known, symmetric = run.mat.isSymmetricKnown()
    p.symmetric = bool(symmetric) if known and symmetric else _symmetric_to_rounding(run.mat)
    if not p.symmetric:
        check_nonsymmetric(run.case.path, run.case.solve)
    run.operator, run.deflation = run.mat, run.null_space
    run.n_components = len(run.null_space)
    run.nnz = int(run.mat.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"])
    run.method, run.why = lambda_min_method(run.case, run.kernel)
    run.say(f"  read {p.path}: N = {p.n_particles}, {run.nnz} non-zeros, "
            f"{'symmetric' if p.symmetric else 'not symmetric'}; null space: {described}")


def _symmetric_to_rounding(mat: PETSc.Mat) -> bool:
    """‖A − Aᵀ‖_F ≤ ``SYMMETRY_RTOL`` ‖A‖_F (a file written with 17 digits keeps S_ab and S_ba a
    rounding apart; PETSc's own test is exact)."""
    from .solve.petsc.nonsymmetric import asymmetry

    return bool(asymmetry(mat) <= SYMMETRY_RTOL)


def _assembly(run: _Run) -> None:
    """This rank's rows of -L (Eqs. (1)-(2)), and of P_ρ when λ_min's multigrid is built from it."""
    run.method, run.why = lambda_min_method(run.case, run.kernel)
    run.radius = preconditioner_radius(run.case, run.method, run.kernel, run.options)
    run.rows = rows_of_range(run.particles, run.kernel, run.start, run.end, run.radius)
    run.nnz = run.comm.allreduce(run.rows.nnz, op=MPI.SUM)


def _multigrid_matrix(run: _Run) -> None:
    """Keep P_ρ only where it keeps ``MIN_KEPT_DIAGONAL`` of every particle's diagonal."""
    comm, spacing = run.comm, run.particles.spacing
    kept = comm.allreduce(smallest_kept_diagonal(run.rows), op=MPI.MIN)
    if kept < MIN_KEPT_DIAGONAL:
        run.say(f"  P_ρ (the pairs within ρ = {run.radius / spacing:.3g} δr) keeps only {kept:.2f} of some "
                f"particle's diagonal (below {MIN_KEPT_DIAGONAL:g}): the multigrid is built from -L itself")
        run.rows.truncated, run.radius = None, None
        return
    run.pc_nnz = comm.allreduce(run.rows.truncated.nnz, op=MPI.SUM)
    run.say(f"  the multigrid's matrix P_ρ: the pairs within ρ = {run.radius / spacing:.3g} δr "
            f"({run.case.solve.lambda_min_pc_moment:g} of -L's long-wave moment), {run.pc_nnz} non-zeros "
            f"({run.pc_nnz / run.nnz:.2f} of -L's)")


def _components(run: _Run) -> None:
    """The connected components of the neighbour graph (the null space, Eq. (3)); on a set that is
    not a lattice (a snapshot, a splash) also those of its strong links (``DETACHED_LINK``)."""
    release_freed_memory()
    run.n_components, run.labels = connected_components(run.rows, run.comm)
    if not run.particles.is_lattice:  # the fluid's graph: extrapolated walls' rows come after
        d = run.rows.diagonal()
        top = run.comm.allreduce(float(d.max()) if len(d) else 0.0, op=MPI.MAX)
        strong = run.rows.strong_part(DETACHED_LINK * top)
        n_strong, run.strong_labels = connected_components(strong, run.comm)
        del strong
        run.weak_groups = weakest_groups(run.rows, run.labels, run.n_components, run.strong_labels, n_strong,
                                         DETACHED_LINK * top, run.comm, DETACHED_GROUPS)
    release_freed_memory()


#: A warning when a Rayleigh quotient bounds κ above this (a particle or a group held by
#: couplings this much weaker than the strongest row's: a splash, a droplet, a stray particle).
DETACHED_KAPPA = 1e4
#: The links a nearly detached group is looked for along: those weaker than this share of the
#: largest row sum (a group that hangs on by such links only is a component of the others' graph).
DETACHED_LINK = 1.0 / DETACHED_KAPPA
#: The groups of the strong links' graph whose Rayleigh quotients are taken (the fewest particles first).
DETACHED_GROUPS = 8


def _nearly_detached(run: _Run) -> None:
    """The particles whose indicator bounds the spectrum most (docs/solvers.md §7): for a set G of
    the operator's rows, u = V^½ 1_G with the null vectors z removed gives
    λ_min ≤ uᵀAu / (uᵀu − Σ_z (zᵀu)²) (for G = {a}: D_a/(1 − V_a/Σ_c V), or D_a with rows
    removed), and λ_max ≥ max_b D_b; for a non-symmetric operator (extrapolated walls)
    σ_min ≤ ‖A v‖/‖v‖, v = u − Σ_z (zᵀu) z, and σ_max ≥ max_b |D_b|, so κ₂ ≥ their ratio.  G is the
    particle with the smallest non-zero diagonal, and on a set that is not a lattice each of the
    ``DETACHED_GROUPS`` groups of the strong links' graph whose quotients on the rows before any
    removal are the smallest (``components.weakest_groups``); warned when κ's bound passes
    ``DETACHED_KAPPA``."""
    comm, operator = run.comm, run.operator
    d = operator.getDiagonal()
    diagonal = d.getArray().copy()
    d.destroy()
    rows = run.kept_rows
    top = comm.allreduce(float(np.abs(diagonal).max()) if len(diagonal) else 0.0, op=MPI.MAX)
    coupled = diagonal > 0.0  # an isolated particle is a component of its own, deflated
    local = ((float(diagonal[coupled].min()), int(rows[coupled][np.argmin(diagonal[coupled])]))
             if coupled.any() else (np.inf, -1))
    _, a = comm.allreduce(local, op=MPI.MIN)
    if top <= 0.0 or a < 0:
        return
    groups = [(rows == a, np.nan)]  # (own rows of G, its strongest link to the rest: groups only)
    if run.weak_groups is not None:
        own = run.strong_labels[rows - run.start]
        groups += [(np.isin(own, members), link) for members, link in run.weak_groups]
    weights = run.kept_weights
    u, v, product = operator.createVecRight(), operator.createVecRight(), operator.createVecLeft()
    best = (np.inf, 0, None, np.nan)
    for members, link in groups:
        u.setArray(np.where(members, 1.0 if weights is None else weights, 0.0))
        count = comm.allreduce(int(members.sum()), op=MPI.SUM)
        quotient = _indicator_quotient(run, u, v, product)
        if count and quotient < best[0]:
            best = (quotient, count, members, link)
    for x in (u, v, product):
        x.destroy()
    bound, count, members, link = best
    if not np.isfinite(bound) or bound <= 0.0:
        return
    run.results.kappa_lower_bound = top / bound
    if top / bound > DETACHED_KAPPA:
        run.results.n_detached = count
        _say_detached(run, rows[members], count, bound, top, link, diagonal[members].sum())


def _indicator_quotient(run: _Run, u, v, product) -> float:
    """For u, the indicator of ``_nearly_detached``: its Rayleigh quotient past the null space (a
    symmetric operator: a bound on λ_min), or ‖A v‖/‖v‖ with v = u less its null components (else: a
    bound on σ_min); inf when u is all but null ("v", "product": work vectors)."""
    operator = run.operator
    norm2 = u.dot(u)
    if run.symmetric:
        operator.mult(u, product)
        projected = norm2 - sum(z.dot(u) ** 2 for z in run.deflation)
        return u.dot(product) / projected if projected > 1e-12 * norm2 else math.inf
    u.copy(v)
    for z in run.deflation:
        v.axpy(-z.dot(u), z)
    projected = v.dot(v)
    if projected <= 1e-12 * norm2:
        return math.inf
    operator.mult(v, product)
    return product.norm() / math.sqrt(projected)


def _say_detached(run: _Run, members: np.ndarray, count: int, bound: float, top: float, link: float,
                  diagonal: float) -> None:
    """The warning of ``_nearly_detached`` for the particle or group ``members`` (this rank's, global
    indices; ``count`` in all): where it is, and its bounds; a group's centre and extent as minimum
    images about its first particle (a periodic box)."""
    comm, particles = run.comm, run.particles
    kappa = (f"λ_min ≤ {bound:.3g} and κ ≥ {top / bound:.3g}" if run.symmetric
             else f"σ_min ≤ {bound:.3g} and κ₂ ≥ {top / bound:.3g}")
    first = comm.allreduce(int(members.min()) if len(members) else np.iinfo(np.int64).max, op=MPI.MIN)
    origin = particles.positions([first])[0]
    if count == 1:
        share = comm.allreduce(float(diagonal), op=MPI.SUM) / top
        run.say(f"  warning: particle {first} (at {', '.join(f'{x:.6g}' for x in origin)}) is nearly detached: "
                f"its diagonal is {share:.1e} of the largest, so {kappa} from its row alone (a splash or a stray "
                "particle: remove it, or put p = 0 on it with free_surface: dirichlet)")
        return
    offsets = particles.positions(members) - origin
    box = particles.box
    if box is not None:
        offsets -= box * np.round(offsets / box)
    shift = comm.allreduce(offsets.sum(axis=0), op=MPI.SUM) / count
    centre = origin + shift if box is None else np.mod(origin + shift, box)
    extent = comm.allreduce(float(np.linalg.norm(offsets - shift, axis=1).max()) if len(offsets) else 0.0,
                            op=MPI.MAX)
    run.say(f"  warning: a group of {count} particles (the first {first}) around "
            f"({', '.join(f'{x:.6g}' for x in centre)}), all within {extent / particles.spacing:.3g} δr of it, "
            f"is nearly detached: its strongest link to the rest is {link / top:.1e} of the largest row sum, so "
            f"{kappa} from these particles alone (a splash or a droplet: remove them, or put p = 0 on them "
            "with free_surface: dirichlet)")


def _wall_rows(run: _Run) -> None:
    """Extrapolated walls: the wall part of the fluid rows (``operator/walls.wall_rows``) added to
    the rows of the fluid, after the components (found on the fluid's symmetric graph)."""
    wall_part = wall_rows_of_range(run.particles, run.kernel, run.start, run.end)
    rows = run.rows
    run.rows = LocalRows.from_scipy(rows.to_scipy() + wall_part, run.start, rows.null_weights)
    run.nnz = run.comm.allreduce(run.rows.nnz, op=MPI.SUM)
    _count_walls(run)


def _count_walls(run: _Run) -> None:
    """The wall particles, and those with a fluid particle within their support (the others
    couple to nothing and are left out: ``operator/walls.coupled_walls``), over all ranks."""
    walls, _ = wall_set(run.particles, run.kernel)
    coupled = coupled_walls(run.own_positions, walls, run.kernel.support_radius).astype(np.int8)
    run.comm.Allreduce(MPI.IN_PLACE, coupled, op=MPI.MAX)
    run.n_walls, run.n_walls_used = len(walls), int(coupled.sum())


def _matrix(run: _Run) -> None:
    """The PETSc matrices on the rows' own arrays, and the null space of -L (Eq. (3))."""
    rows = run.rows
    run.mat = create_matrix(rows, run.comm)
    # the ghost entries a product receives: PETSc renumbered the off-diagonal block's columns to 0..g-1
    off = rows.off_indices if run.comm.size > 1 else None
    run.ghosts = run.comm.allgather(int(off.max()) + 1 if off is not None and len(off) else 0)
    run.pc_mat = None if rows.truncated is None else create_matrix(rows.truncated, run.comm)
    rows.truncated = None  # its arrays now belong to pc_mat, freed with it
    run.null_weights = rows.null_weights
    run.null_space = ([constant_vector(run.mat, rows.null_weights)] if run.n_components == 1
                      else indicator_vectors(run.mat, run.labels, run.n_components, rows.null_weights))
    run.operator, run.deflation = run.mat, run.null_space


def _reduction(run: _Run) -> None:
    """-L without the rows and columns of the pinned particle or of the Dirichlet particles; the
    reduced matrix is a copy, so -L and its rows are freed before the solves."""
    weights = run.null_weights
    if run.case.solve.constant_mode == "pin":
        run.removed = np.zeros(run.end - run.start, dtype=bool)
        run.removed[:1] = run.start == 0
    else:
        run.removed = run.surface
    run.operator, run.deflation = reduced_matrix(run.mat, run.removed, run.labels, run.n_components, weights)
    if run.pc_mat is not None:  # the same rows and columns removed from P_ρ
        reduced_pc, its_null = reduced_matrix(run.pc_mat, run.removed, run.labels, run.n_components, weights)
        for v in its_null:
            v.destroy()
        run.pc_mat.destroy()
        run.pc_mat = reduced_pc
    for v in run.null_space:
        v.destroy()
    run.null_space = []
    run.mat.destroy()
    run.rows = None
    release_freed_memory()


def _extremes(run: _Run) -> None:
    """λ_min (null space removed) and λ_max, each certified to ``solve.tol``, and κ."""
    if not run.symmetric:
        return _nonsymmetric_extremes(run)
    case, say, particles = run.case, run.say, run.particles
    method, top = run.method, lambda_max_method(case)
    initial, weighted = _warm_initial(run, {"lambda_min": method, "lambda_max": top[0]})
    reduced = _reduced_top(run, top[0], weighted.get("lambda_max"))
    if method in STARTED_FROM_BOX_MODES and (run.warm_started < 2 or "lambda_min" not in initial):
        # the box's lowest modes: cold, or beside the vectors mapped from one snapshot (Rayleigh–Ritz on
        # their span takes the smooth part at the new positions: docs/performance.md, "Warm starts")
        initial["lambda_min"] = (initial.get("lambda_min", [])
                                 + starting_modes(case, run.operator, run.unknowns, run.kept_weights, run.comm))
    say(f"  lambda_min by {method}: {run.why}; lambda_max by {top[0]}: {top[1]}; "
        f"relative error wanted {case.solve.tol:g}")
    solves, run.vectors = solve_extremes(
        run.operator, run.deflation, case.solve.tol, {"lambda_min": method, "lambda_max": top[0]},
        {"lambda_min": lambda_min_ncv(method, case.solve.lambda_min_ncv), "lambda_max": case.solve.lambda_max_ncv},
        user_options=run.options, vectors=case.output.eigenvectors, max_steps=case.solve.max_steps,
        nev={"lambda_min": case.solve.lambda_min_nev or lambda_min_nev(particles, method),
             "lambda_max": case.solve.lambda_max_nev or lambda_max_nev(particles)},
        log=say, initial=initial, preconditioner_mat=run.pc_mat,
        residual_bound=() if particles.is_lattice else ("lambda_max",), progress_seconds=run.progress_seconds,
        spaces=run.spaces, first_residual_tol=None if run.warm is None else run.warm.residual_tols,
        preconditioner=run.reused, kept_preconditioner=run.kept_pc if run.carry else None, reduced=reduced,
    )
    if run.reused is not None:
        solves["lambda_min"].pc_age = run.reused_from.age + 1
        solves["lambda_min"].pc_matrix_radius = run.radius
    elif "lambda_min" in run.kept_pc:
        solves["lambda_min"].pc_age = 0
    if run.pc_mat is not None:
        run.pc_mat.destroy()  # freed by solve_extremes before λ_max, unless λ_min was dense
        run.pc_mat = None
        if method in PRECONDITIONED:
            solves["lambda_min"].pc_matrix_radius = run.radius
            solves["lambda_min"].pc_matrix_nnz = run.pc_nnz
    _store_extremes(run, solves)


def _warm_start(run: _Run) -> None:
    """The previous snapshot's Ritz vectors at this snapshot's own kept rows (``solve/warm.py``:
    each particle takes its previous self's value by identity, else its nearest previous
    particle's), times V^½ with per-particle volumes."""
    particles, rows = run.particles, run.kept_rows
    identity = getattr(particles, "identity", None)
    positions = particles.positions(rows)
    mapping = previous_index(run.warm, positions, None if identity is None else identity[rows], particles.box)
    comm = run.comm
    total, count = comm.allreduce(np.array(mean_displacement(run.warm, positions, mapping.index, particles.box)),
                                  op=MPI.SUM)
    run.moved = total / max(count, 1) / particles.spacing
    if run.moved > MAX_MEAN_DISPLACEMENT:  # the previous modes are no better a start than the box's
        run.mapping_said = (f"not used: the particles moved {run.moved:.3g} δr on average since the previous "
                            f"snapshot (more than {MAX_MEAN_DISPLACEMENT:g} δr); a cold start")
        return
    for name in ("lambda_min", "lambda_max"):
        start = start_vectors(run.warm, name, mapping, np.arange(len(rows)), run.kept_weights)
        if start is not None:
            run.starts[name] = start
    counts = comm.allreduce(np.array([mapping.by_identity, mapping.by_position]), op=MPI.SUM)
    farthest = comm.allreduce(mapping.max_distance, op=MPI.MAX)
    run.mapping_said = (Mapping(mapping.index, int(counts[0]), int(counts[1]), farthest).describe(particles.spacing)
                        + f", moved {run.moved:.3g} δr on average")
    run.warm_started = 1
    run.all_by_identity = int(counts[1]) == 0
    _earlier_start(run, positions, None if identity is None else identity[rows])
    _reuse_preconditioner(run, mapping, int(counts[1]))


def _earlier_start(run: _Run, positions, identity) -> None:
    """The snapshot before the previous one's Ritz vectors at this snapshot's rows (``earlier_starts``),
    when it was warm started too (so neither step moved more than the guard) and every particle of
    both is matched by identity: with the previous ones they span the extrapolation in time, whose
    error is second order in the step (``warm.extrapolated``)."""
    earlier = run.warm.earlier
    if earlier is None or not run.all_by_identity:
        return
    mapping = previous_index(earlier, positions, identity, run.particles.box)
    if run.comm.allreduce(mapping.by_position, op=MPI.SUM):
        return
    for name in run.starts:
        start = start_vectors(earlier, name, mapping, np.arange(len(positions)), run.kept_weights)
        if start is not None:
            run.earlier_starts[name] = start
    if run.earlier_starts:
        run.warm_started = 2
        run.mapping_said += "; the snapshot before it too (an extrapolation in time)"


def _reuse_preconditioner(run: _Run, mapping: Mapping, by_position: int) -> None:
    """The previous snapshot's λ_min hierarchy for this one (``solve/petsc/reuse.py``), applied in its
    rows' order, when the project's Davidson solves λ_min, every row was matched by identity one to
    one (the same particles kept) and the rebuilding rule allows it; else this run builds its own."""
    carried = run.warm.preconditioner
    user_slepc = "eps_type" in run.options or "lambda_min_eps_type" in run.options
    if carried is None or run.method not in OWN_DAVIDSON or user_slepc:
        return
    reason = carried.rebuild_reason(run.comm.size, run.moved)
    to_previous = None
    if not reason:
        previous_of_rows = np.concatenate(run.comm.allgather(mapping.index))
        to_previous = None if by_position else permutation_to_previous(carried.rows, run.warm.n_particles,
                                                                       previous_of_rows)
        if to_previous is None:
            reason = "the rows are not the previous ones one to one (matched by position, or N changed)"
    if reason:
        run.pc_said = f"; λ_min's {carried.pc_type} hierarchy rebuilt: {reason}"
        return
    run.reused, run.reused_from = permuted_ksp(carried, run.operator, to_previous), carried
    run.to_previous = to_previous
    run.pc_said = (f"; λ_min preconditioned by the {carried.pc_type} hierarchy of {carried.age + 1} "
                   f"snapshot(s) before, permuted to this one's rows")
    if run.pc_mat is not None:  # P_ρ is not needed
        run.pc_mat.destroy()
        run.pc_mat = None


#: The values of a reduced λ_max solve (``_reduced_top``): the top two, from their two vectors.
REDUCED_TOP_VALUES = 2


def _reduced_top(run: _Run, top_method: str, weighted: tuple | None) -> dict:
    """{'lambda_max': ReducedStart} when this snapshot's λ_max may be solved for its top two values
    alone, from the previous snapshot's top two vectors (``weighted``: the Krylov–Schur start's
    columns and residuals, ``_krylov_columns``; the first two, weighted as ``_warm_initial``
    weights them all), else {}: a warm-started Krylov–Schur solve certified by its residual (a set
    that is not a lattice), its values and ncv the project's, and the previous snapshot's top two
    values separated (``warm.separated_top``).  Its result is kept only while the top stays
    separated and its largest value on its branch (``warm.top_left_separated``); else λ_max is
    solved again as a cold run solves it, from the usual start (docs/solvers.md §3)."""
    case, user, tol = run.case, run.options, run.case.solve.tol
    previous = None if run.warm is None else np.atleast_1d(run.warm.values.get("lambda_max", np.nan))
    chosen = any(f"{prefix}eps_{key}" in user for prefix in ("", "lambda_max_") for key in ("type", "nev", "ncv"))
    if (top_method != "krylovschur" or chosen or case.solve.lambda_max_nev or run.particles.is_lattice
            or weighted is None or weighted[0].shape[1] < REDUCED_TOP_VALUES or previous is None
            or not separated_top(previous, tol)):
        return {}
    columns, residuals = weighted
    vector = run.operator.createVecRight()
    vector.setArray(np.ascontiguousarray(residual_weighted(columns[:, :REDUCED_TOP_VALUES],
                                                           residuals[:REDUCED_TOP_VALUES])))
    previous = tuple(float(v) for v in previous[:REDUCED_TOP_VALUES])
    return {"lambda_max": ReducedStart(REDUCED_TOP_VALUES, [vector],
                                       lambda values: top_left_separated(previous, values, tol))}


def _warm_initial(run: _Run, methods: dict) -> tuple[dict, dict]:
    """({name: [Vec]} of the warm start, {name: (columns, residuals)} of its Krylov–Schur ends):
    every carried vector for a solve that searches its whole start (the Davidson methods: the
    previous lowest shell, and the one before's when it is carried: their span holds the
    extrapolation in time); for a Krylov–Schur solve (which starts from one vector) the columns of
    ``_krylov_columns`` weighted by the inverse of their residuals (``warm.residual_weighted``);
    nothing for the Lanczos run."""
    out, weighted = {}, {}
    for name, start in run.starts.items():
        method, user = methods[name], run.options
        eps_type = user.get(f"{name}_eps_type", user.get("eps_type"))
        earlier = run.earlier_starts.get(name)
        if method in STARTED_FROM_BOX_MODES or eps_type in DAVIDSON:
            columns = start.T if earlier is None else np.column_stack([start, earlier]).T
        elif method == "krylovschur" or eps_type is not None:
            weighted[name] = _krylov_columns(run, start, earlier)
            columns = [residual_weighted(*weighted[name])]
        else:
            continue
        out[name] = []
        for column in columns:
            v = run.operator.createVecRight()
            v.setArray(np.ascontiguousarray(column))
            out[name].append(v)
    run.starts, run.earlier_starts = {}, {}
    return out, weighted


def _krylov_columns(run: _Run, start: np.ndarray, earlier: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(columns, relative residuals) of a Krylov–Schur solve's start: the carried vectors
    (extrapolated in time when the snapshot before is carried too and every particle matched by
    identity) and each one's relative residual on this snapshot's operator (one product each)."""
    if earlier is not None and run.all_by_identity:
        dot = lambda a, b: run.comm.allreduce(float(a @ b), op=MPI.SUM)  # noqa: E731
        start = np.column_stack([extrapolated(start[:, j], earlier[:, j], dot)
                                 for j in range(min(start.shape[1], earlier.shape[1]))])
    x = run.operator.createVecRight()
    residuals = []
    for column in start.T:
        x.setArray(np.ascontiguousarray(column))
        residuals.append(rayleigh_residual(run.operator, x))
    x.destroy()
    return start, np.asarray(residuals)


def _carry(run: _Run) -> None:
    """What the next snapshot starts from (``results.carried``, the same on every rank): the
    converged Ritz vectors of each solve as fields in global order (``warm.fields_of``), the
    positions, identities and each solve's value, last residual tolerance and method."""
    comm, particles, solves = run.comm, run.particles, run.results.solves
    n = particles.n_particles
    kept = None if run.removed is None else np.concatenate(comm.allgather(~run.removed))
    weights = None if run.null_weights is None else np.concatenate(comm.allgather(run.null_weights))
    identity = getattr(particles, "identity", None)
    carried = Carried(positions=particles.positions(np.arange(n)), box=particles.box,
                      identity=None if identity is None else np.asarray(identity))
    for name, space in (run.spaces or {}).items():
        local = np.column_stack([v.getArray() for v in space]) if space else np.zeros((run.end - run.start, 0))
        carried.fields[name] = fields_of(np.concatenate(comm.allgather(local)), kept, weights)
        for v in space:
            v.destroy()
    run.spaces = {}
    carried.preconditioner = _carried_preconditioner(run, kept)
    carried.earlier = run.warm.as_earlier() if run.warm_started else None
    for name in ("lambda_min", "lambda_max"):
        s = solves.get(name, {})
        carried.values[name] = np.asarray(s.get("ritz_values") or (s.get("value", np.nan),), dtype=float)
        carried.residual_tols[name] = s.get("residual_tol", np.nan)
        carried.methods[name] = s.get("method", "")
        carried.relative_errors[name] = s.get("relative_error_estimate", np.nan)
    run.results.carried = carried


def _carried_preconditioner(run: _Run, kept) -> CarriedPreconditioner | None:
    """The λ_min hierarchy the next snapshot may reuse: the one reused here, a snapshot older, or the
    one built here with its operator rows' particles; its Davidson steps (the rebuilding rule's)."""
    steps = int(run.results.solves.get("lambda_min", {}).get("iterations", 0))
    n = run.particles.n_particles
    rows = np.arange(n) if kept is None else np.flatnonzero(kept)  # the operator rows' particles
    if run.reused_from is not None:  # the hierarchy's rows, as this snapshot's particles
        old, of_row = run.reused_from, np.empty_like(rows)
        of_row[run.to_previous] = rows
        return CarriedPreconditioner(old.ksp, of_row, old.ranks, old.age + 1, min(old.best_steps, steps), steps,
                                     old.pc_type, old.moved + run.moved)
    ksp = run.kept_pc.pop("lambda_min", None)
    if ksp is None:
        return None
    return CarriedPreconditioner(ksp, rows, run.comm.size, 0, steps, steps, ksp.getPC().getType())


def _nonsymmetric_extremes(run: _Run) -> None:
    """A non-symmetric operator: the eigenvalues of extreme magnitude (κ_eig = |λ|_max/|λ|_min,
    the null space removed), the extreme singular values (κ₂ = σ_max/σ_min), the asymmetry."""
    from .solve.petsc.nonsymmetric import nonsymmetric_extremes

    case, results, say = run.case, run.results, run.say
    say(f"  lambda_min, lambda_max by magnitude, sigma_min, sigma_max: {run.why}; relative error wanted "
        f"{case.solve.tol:g}")
    found = nonsymmetric_extremes(run.operator, run.deflation, case.solve.tol, user_options=run.options, log=say)
    run.left_null = found["left_null_space"]
    solves = {k: found[k] for k in ("lambda_min", "lambda_max", "sigma_min", "sigma_max")}
    results.solves = {k: v.as_dict() for k, v in solves.items()}
    for k in ("lambda_min", "lambda_max"):
        s = solves[k]
        value = complex(s.value_real, s.value_imag)
        setattr(results, k, value.real if value.imag == 0.0 else value)
        say(f"  {k} = {value.real:.12g}{value.imag:+.12g}i ± {s.error_estimate:.1e} (|λ| = {s.magnitude:.12g}, "
            f"eigenvalue condition {s.condition:.3g}, relative error estimate {s.relative_error_estimate:.1e})")
    results.condition_number = solves["lambda_max"].magnitude / solves["lambda_min"].magnitude
    results.condition_number_error_estimate = (solves["lambda_min"].relative_error_estimate
                                               + solves["lambda_max"].relative_error_estimate)
    results.condition_number_2 = solves["sigma_max"].magnitude / solves["sigma_min"].magnitude
    results.condition_number_2_error_estimate = (solves["sigma_min"].relative_error_estimate
                                                 + solves["sigma_max"].relative_error_estimate)
    results.asymmetry = found["asymmetry"]
    say(f"  sigma_min = {solves['sigma_min'].magnitude:.12g}, sigma_max = {solves['sigma_max'].magnitude:.12g}; "
        f"condition_number_2 = {results.condition_number_2:.12g} (relative error estimate "
        f"{results.condition_number_2_error_estimate:.1e}); asymmetry ‖A − Aᵀ‖_F/‖A‖_F = {results.asymmetry:.3g}")


def _store_extremes(run: _Run, solves: dict) -> None:
    results, say = run.results, run.say
    for k, s in solves.items():
        run.timings[k] = run.comm.allreduce(s.seconds, op=MPI.MAX)
    results.solves = {k: v.as_dict() for k, v in solves.items()}
    results.lambda_min = solves["lambda_min"].value
    results.lambda_max = solves["lambda_max"].value
    results.condition_number = results.lambda_max / results.lambda_min
    results.condition_number_error_estimate = (solves["lambda_min"].relative_error_estimate
                                               + solves["lambda_max"].relative_error_estimate)
    for k in ("lambda_min", "lambda_max"):
        s = solves[k]
        products = f"{s.matvecs} products" if s.matvecs >= 0 else f"{s.iterations} it"
        say(f"  {k} = {s.value:.15g} ± {s.error_estimate:.1e} ({s.method}, {products}, "
            f"relative error estimate {s.relative_error_estimate:.1e})")
        if s.limited_by_rounding:
            say(f"  warning: {k}: double precision limits its relative error to about "
                f"{s.relative_error_estimate:.1e}, above the {run.case.solve.tol:g} asked for")


def _preconditioned(run: _Run) -> None:
    """The spectra of M⁻¹(-L) and the PPE's preconditioned CG solve, per preconditioner."""
    case, rhs = run.case, None
    if case.solve.ppe.rhs != "random":  # the operator's own rows are the own particles left as unknowns
        rows_left = (np.arange(run.start, run.end) if run.removed is None
                     else run.start + np.flatnonzero(~run.removed))
        rhs = run.particles.point_field(case.solve.ppe.rhs, "ppe.rhs", "the PPE's right-hand side")[rows_left]
    if not run.symmetric:
        run.results.preconditioned = study_gmres(run.operator, run.deflation, run.left_null, case.solve, run.comm,
                                                 rhs=rhs, user_options=run.options, log=run.say)
        return
    run.results.preconditioned = study_preconditioners(run.operator, run.deflation, case.solve, run.comm, rhs=rhs,
                                                       user_options=run.options, log=run.say)


def _spectrum(run: _Run) -> None:
    """Every eigenvalue by dense LAPACK; without ``extremes``, λ_min and λ_max from it."""
    results = run.results
    results.eigenvalues = full_spectrum(run.operator, run.symmetric)
    if run.case.solve.extremes:
        return
    if len(run.deflation) >= len(results.eigenvalues):
        raise NotConvergedError(f"no non-zero eigenvalue: all {len(run.deflation)} eigenvalues belong to the "
                                "null space (no particle has a neighbour within the support)")
    results.lambda_min = float(results.eigenvalues[len(run.deflation)])
    results.lambda_max = float(results.eigenvalues[-1])
    results.condition_number = results.lambda_max / results.lambda_min
    if run.symmetric:  # LAPACK's bound on every eigenvalue, relative to each end (a general matrix has none)
        bound = dense_error_bound(results.eigenvalues)
        results.condition_number_error_estimate = bound / abs(results.lambda_min) + bound / abs(results.lambda_max)


def _density(run: _Run) -> None:
    """The spectral density by the kernel polynomial method."""
    d, results = run.case.solve.density, run.results
    upper = 1.01 * results.lambda_max if run.case.solve.extremes else gershgorin_upper(run.operator)
    results.density = kpm_density(run.operator, 0.0, upper, d.moments, d.vectors, d.points, d.seed, run.deflation)


def _theory(run: _Run) -> None:
    """The exact and approximate theory beside the numbers: a perfect periodic lattice's (Eq. (20)),
    or a free-surface box's lowest mode."""
    p = run.particles
    if p.is_perfect_periodic_lattice:
        _add_lattice_theory(run.results, run.kernel, p, run.say)
    elif p.has_exact_theory:
        _add_mirror_theory(run.results, run.kernel, p, run.say)
    else:
        _add_free_surface_theory(run)


def _eigenvectors(run: _Run) -> None:
    """The extreme eigenvectors gathered on rank 0, zero on the removed particles."""
    comm, results = run.comm, run.results
    results.eigenvectors = {k: _gather(comm, v.getArray().copy()) for k, v in run.vectors.items()}
    kept = None if run.removed is None else _gather(comm, ~run.removed)
    if kept is not None and comm.rank == 0:
        results.eigenvectors = {k: _expand(v, kept) for k, v in results.eigenvectors.items()}


def _expand(values: np.ndarray, kept: np.ndarray) -> np.ndarray:
    full = np.zeros(len(kept))
    full[kept] = values
    return full


def _has_theory(case: Case) -> bool:
    """A perfect periodic lattice (Eq. (20)), a box closed by mirror walls, or a box with walls
    or a free surface (its lowest mode)."""
    p = case.particles
    if case.theory != "auto" or case.solve.constant_mode != "deflate" or getattr(p, "is_matrix", False):
        return False
    return p.is_perfect_periodic_lattice or not p.periodic


def _warm_solves(run: _Run) -> bool:
    """Whether the run's extremes are the symmetric solves a warm start applies to (an assembled
    particle set's: a user's matrix has no positions to map)."""
    return run.case.solve.extremes and run.symmetric and run.operator is not None and not _is_matrix(run)


def _is_matrix(run: _Run) -> bool:
    return getattr(run.particles, "is_matrix", False)


def _numerical(case: Case) -> bool:
    """Whether the case asks for anything of the matrix (else a perfect periodic lattice's theory answers)."""
    return case.solve.extremes or case.solve.spectrum != "none" or bool(case.solve.preconditioners)


# -- what the stages print, once timed ---------------------------------------------------------
def _said_surface(run: _Run) -> str:
    return (f"  free surface: {run.n_surface} particles by {run.case.surface.rule(run.particles.dim)} in "
            f"{run.timings['surface']:.3f} s; p = 0 on them (Dirichlet): their rows and columns removed, "
            f"{run.particles.n_particles - run.n_surface} unknowns")


def _said_matrix(run: _Run) -> str:
    mib = run.comm.allreduce(run.rows.nbytes, op=MPI.SUM) / 2**20
    line = (f"  connected components: {run.n_components} in {run.timings['components']:.3f} s; PETSc matrix "
            f"({mib:.0f} MiB, the rows' own arrays) in {run.timings['matrix']:.3f} s")
    if run.n_components > 1:
        line += (f"\n  the neighbour graph has {run.n_components} connected components: "
                 f"{run.n_components - 1} extra null vectors are deflated as well")
    return line


def _said_extremes(run: _Run) -> str:
    r = run.results
    return (f"  condition_number = {r.condition_number:.15g} (relative error estimate "
            f"{r.condition_number_error_estimate:.1e}) in {run.timings['extremes']:.3f} s")


def _said_spectrum(run: _Run) -> str:
    r = run.results
    line = f"  full spectrum: {len(r.eigenvalues)} eigenvalues by LAPACK in {run.timings['spectrum']:.3f} s"
    if not run.case.solve.extremes:
        line += f"\n  condition_number = {r.condition_number:.15g} (from the full spectrum"
        if np.isfinite(r.condition_number_error_estimate):
            line += (f"; relative error estimate {r.condition_number_error_estimate:.1e}, LAPACK's "
                     f"{ROUNDING_FLOOR:g} ε ‖A‖")
        line += ")"
    return line


def _said_density(run: _Run) -> str:
    d = run.case.solve.density
    return f"  spectral density: {d.moments} Chebyshev moments, {d.vectors} probes in {run.timings['density']:.3f} s"


REPORTS = {
    "surface": _said_surface,
    "assembly": lambda run: (f"  assembled -L: {run.nnz} non-zeros ({run.nnz / run.particles.n_particles:.1f} a row) "
                             f"in {run.timings['assembly']:.3f} s"),
    "wall_rows": lambda run: (f"  wall particles: {run.n_walls}, {run.n_walls_used} with fluid within their support "
                              f"(the other {run.n_walls - run.n_walls_used} couple to nothing and are left out); "
                              f"rows with the walls' Shepard pressures in {run.timings['wall_rows']:.3f} s"),
    "matrix": _said_matrix,
    "warm_start": lambda run: (f"  warm start from the previous snapshot ({run.warm.n_particles} particles): "
                               f"{run.mapping_said}{run.pc_said}, in {run.timings['warm_start']:.3f} s"),
    "extremes": _said_extremes,
    "spectrum": _said_spectrum,
    "density": _said_density,
}


def _announce(run: _Run) -> None:
    case, particles, say = run.case, run.particles, run.say
    comm = run.comm
    if getattr(particles, "is_matrix", False):
        say(f"{case.name}: a user's matrix, {particles.path}, N = {particles.n_particles}, "
            f"{comm.size} rank{'s' if comm.size > 1 else ''}")
        return
    walls = particles.walls
    where = ("periodic" if particles.periodic else "free surface" if walls is None
             else walls.describe() + ("" if walls.closed else ", free surface elsewhere"))
    say(f"{case.name}: N = {particles.n_particles} particles in d = {particles.dim}, {run.kernel.name}, "
        f"h/δr = {case.kernel.h_over_dr:g}, {where}, {comm.size} rank{'s' if comm.size > 1 else ''}")
    if not say.quiet and comm.rank == 0 and getattr(particles, "summary", None):  # only said: it may cost
        say(f"  particles: {particles.summary}")
    warning = getattr(particles, "warning", "") or getattr(getattr(particles, "fluid", None), "warning", "")
    if warning:
        say(f"  warning: particles: {warning}")
    if getattr(particles, "uniform_volume", 1.0) is None:
        say("  per-particle volumes: solving the symmetrised S = D - V^1/2 G V^1/2 (same spectrum as -L)")


def _new_results(run: _Run) -> None:
    """The results' description of the run, and the particles gathered on rank 0."""
    case, particles, comm, kernel = run.case, run.particles, run.comm, run.kernel
    own = np.arange(run.start, run.end)
    run.results = Results(
        case_name=case.name, case_text=case.text, n_particles=particles.n_particles, dim=particles.dim,
        mpi_size=comm.size, kernel=kernel.name, h_over_dr=case.kernel.h_over_dr,
        spacing=particles.spacing, sigma=kernel.sigma, F_inf=kernel.F_inf,
        periodic=particles.periodic, n_components=run.n_components, nnz=run.nnz,
        operator=(particles.walls.model if particles.walls is not None else "pinned"
                  if case.solve.constant_mode == "pin" else "dirichlet" if case.surface.dirichlet else "deflated"),
        timings=run.timings, ghosts=list(run.ghosts),
        versions={"petsc": "%d.%d.%d" % PETSc.Sys.getVersion(), "slepc": "%d.%d.%d" % SLEPc.Sys.getVersion()},
    )
    results = run.results
    results.positions = _gather(comm, particles.positions(own))
    results.volumes = _gather(comm, particles.volumes(own))
    results.source_index = getattr(particles, "source_index", None) if comm.rank == 0 else None
    results.surface = None if run.surface is None else _gather(comm, run.surface)
    results.n_surface = run.n_surface
    results.free_surface = case.surface.condition
    results.surface_rule = case.surface.rule(particles.dim) if run.surface is not None else ""
    results.walls = "" if particles.walls is None else particles.walls.describe()
    _wall_results(run)
    if getattr(particles, "is_wall", None) is not None:  # wall particles as unknowns
        results.n_fluid, results.n_wall = particles.n_fluid, particles.n_wall
        results.is_wall = _gather(comm, particles.is_wall[run.start:run.end])
    if getattr(particles, "is_matrix", False):  # no kernel: the matrix is the user's
        results.kernel, results.sigma, results.F_inf, results.h_over_dr = "none (a user's matrix)", np.nan, np.nan, np.nan
        results.operator = "user matrix"
    results.symmetric = run.symmetric


def _wall_results(run: _Run) -> None:
    """Where a file's wall particles came from, and the counts of ``_count_walls``."""
    walls = run.particles.walls
    run.results.wall_source = getattr(walls, "source_text", "") or ""
    run.results.n_wall_particles, run.results.n_wall_particles_used = run.n_walls, run.n_walls_used


def _add_free_surface_theory(run: _Run) -> None:
    """λ_min of the box's lowest mode by ``theory.lambda_min_free_surface``, the box being
    ``box_of_unknowns``; κ with λ_max of Eq. (35)."""
    from . import theory

    case, results = run.case, run.results
    _, lengths = box_of_unknowns(case, run.unknowns, run.comm)
    top = theory.lambda_max_eq35(run.kernel)
    if case.particles.walls is None:
        lam = theory.lambda_min_free_surface(run.kernel, lengths, case.surface.condition)
        results.theory = {"free_surface_lengths": lengths, "lambda_min_free_surface": lam,
                          "lambda_max_eq35": top, "condition_number_free_surface": top / lam}
        what = f"lowest {case.surface.condition} mode"
    else:
        faces = box_faces(case)
        lam = theory.lambda_min_box(run.kernel, lengths, faces)
        results.theory = {"box_lengths": lengths, "box_faces": "; ".join("/".join(f) for f in faces),
                          "lambda_min_box": lam, "lambda_max_eq35": top, "condition_number_box": top / lam}
        what = f"lowest mode ({results.theory['box_faces']})"
    if np.isfinite(results.lambda_min):
        run.say(f"  lambda_min: {what} of a {' × '.join(f'{x:g}' for x in lengths)} box {lam:.6g} (relative "
                f"difference {results.lambda_min / lam - 1:+.2e}); κ with Eq. (35): {top / lam:.6g}")


def _add_lattice_theory(results: Results, kernel, lattice, say) -> None:
    """Exact (Eq. (20)) and approximate values of a perfect periodic lattice beside the numbers."""
    from . import theory

    _add_exact_theory(results, kernel, theory.lattice_summary(kernel, lattice),
                      lambda: theory.exact_modes(kernel, lattice), "(20)", say)


def _add_mirror_theory(results: Results, kernel, lattice, say) -> None:
    """The exact spectrum of a cubic lattice closed by mirror walls (the cosine modes of the
    lattice of side 2L, ``theory/walls.py``) and its approximations beside the numbers."""
    from .theory import walls

    _add_exact_theory(results, kernel, walls.mirror_summary(kernel, lattice),
                      lambda: walls.mirror_modes(kernel, lattice), "(20) with mirror walls", say)


def _add_exact_theory(results: Results, kernel, summary: dict, modes, label: str, say) -> None:
    """``summary`` (the keys of ``theory.lattice_summary``) as ``results.theory``; with a full
    spectrum, the exact one from ``modes()`` (wave vectors, eigenvalues); without any eigenvalue
    computed, the exact ones answer (``results.values_from``)."""
    from . import theory

    results.theory = summary
    if results.eigenvalues is not None:
        k, lam = modes()
        order = np.argsort(lam, kind="stable")
        K = np.linalg.norm(k, axis=1)[order]
        results.eigenvalues_exact = lam[order]
        results.theory_modes = {"wave_numbers": K, "eigenvalues_eq29": theory.lambda_F2(kernel, K)}
    if np.isnan(results.condition_number) and not results.solves and results.eigenvalues is None:
        results.lambda_min, results.lambda_max = summary["lambda_min_exact"], summary["lambda_max_exact"]
        results.condition_number = summary["condition_number_exact"]
        results.values_from = "theory"
        say(f"  no eigenvalue asked: the exact theory answers (Eq. {label})")
        for key in ("lambda_min", "lambda_max", "condition_number"):
            say(f"  {key} = {summary[f'{key}_exact']:.15g} (exact, Eq. {label})")
    elif not np.isnan(results.condition_number):
        for key in ("lambda_min", "lambda_max", "condition_number"):
            exact = summary[f"{key}_exact"]
            say(f"  {key}: exact {label} {exact:.15g}, relative error {getattr(results, key) / exact - 1:+.2e}")
    for key in ("condition_number_eq30_31", "condition_number_eq36", "condition_number_eq48"):
        if np.isfinite(summary.get(key, np.nan)):
            say(f"  {key} = {summary[key]:.6g}")


def _free(run: _Run) -> None:
    """Destroy what the run made (each object once)."""
    vectors = [*run.vectors.values(), *run.null_space, *run.deflation,
               *(v for space in (run.spaces or {}).values() for v in space)]
    for ksp in [run.reused, *run.kept_pc.values()]:
        if ksp is not None:
            ksp.destroy()
    for v in {id(v): v for v in vectors}.values():
        v.destroy()
    for m in {id(m): m for m in (run.operator, run.mat, run.pc_mat) if m is not None}.values():
        m.destroy()  # a no-op once freed


# -- the run ------------------------------------------------------------------------------------
#: (stage, function, needed by the run, why it is skipped otherwise), in the order they run.
STAGES = (
    ("surface", _free_surface, lambda r: r.case.surface.dirichlet, "no Dirichlet free surface"),
    ("read_matrix", _read_matrix, lambda r: _is_matrix(r), "the operator is assembled, not read"),
    ("assembly", _assembly, lambda r: _numerical(r.case) and not _is_matrix(r),
     "no eigenvalue asked (the theory answers), or a user's matrix"),
    ("multigrid_matrix", _multigrid_matrix, lambda r: r.rows is not None and r.rows.truncated is not None,
     "λ_min's method builds no multigrid from P_ρ"),
    ("components", _components, lambda r: r.rows is not None, "no rows assembled"),
    ("wall_rows", _wall_rows, lambda r: r.rows is not None and not r.symmetric, "no extrapolated walls"),
    ("matrix", _matrix, lambda r: r.rows is not None, "no rows assembled"),
    ("results", _new_results, lambda r: True, ""),
    ("reduction", _reduction,
     lambda r: r.mat is not None and (r.case.surface.dirichlet or r.case.solve.constant_mode == "pin"),
     "no particle pinned or removed"),
    ("detached", _nearly_detached, lambda r: r.operator is not None and r.labels is not None,
     "no operator assembled"),
    ("warm_start", _warm_start, lambda r: r.warm is not None and _warm_solves(r),
     "a cold run (no previous snapshot), or no symmetric extremes solved"),
    ("extremes", _extremes, lambda r: r.case.solve.extremes, "solve.extremes is false"),
    ("carry", _carry, lambda r: r.carry and _warm_solves(r), "nothing handed on (carry is false)"),
    ("preconditioned", _preconditioned, lambda r: bool(r.case.solve.preconditioners), "no solve.preconditioners"),
    ("spectrum", _spectrum, lambda r: r.case.solve.spectrum == "full", "solve.spectrum is not full"),
    ("density", _density, lambda r: r.case.solve.spectrum == "density", "solve.spectrum is not density"),
    ("theory", _theory, lambda r: _has_theory(r.case), "theory is off, or none applies to this set"),
    ("eigenvectors", _eigenvectors, lambda r: r.case.output.eigenvectors and r.case.solve.extremes,
     "output.eigenvectors is false"),
)


def run_case(case: Case, comm: MPI.Comm, petsc_options: dict | None = None, quiet: bool = False,
             progress_seconds: float | None = PROGRESS_SECONDS, warm: Carried | None = None,
             carry: bool = False) -> Results:
    """Run ``case`` on ``comm``: the ``STAGES`` it needs, in order.  ``petsc_options``
    (``{'eps_tol': '1e-8', ...}``) are the user's solver options, overriding the case file (plain:
    every solve; prefixed: one solve); long solves print a progress line every
    ``progress_seconds`` (None: never).  A series of snapshots: ``warm`` (the previous run's
    ``results.carried``) starts the extremes' solves from its eigenvectors, mapped onto this
    snapshot's particles (``solve/warm.py``; every value and residual is still this snapshot's
    matrix's); with ``carry`` this run's are gathered into ``results.carried`` (on every rank)
    for the next one, else that is None and costs nothing."""
    particles = case.particles
    run = _Run(case, comm, dict(petsc_options or {}), Reporter(comm, quiet),
               make_kernel(case.kernel.name, max(particles.dim, 1), case.kernel.h_over_dr, particles.spacing),
               progress_seconds, warm=warm, carry=carry, spaces={} if carry else None)
    run.start, run.end = ownership_range(particles.n_particles, comm.rank, comm.size)
    _announce(run)
    skipped = []
    try:
        for stage, function, needed, why in STAGES:
            if not needed(run):
                skipped.append(f"{stage} ({why})")
                continue
            run.timed(stage, function)
            if stage in REPORTS:
                run.say(REPORTS[stage](run))
        if skipped:
            run.say(f"  stages skipped: {'; '.join(skipped)}")
        run.results.warm_started = run.warm_started
        return run.results
    finally:
        _free(run)



__all__ = ["run_case", "NotConvergedError", "Reporter", "STAGES"]
