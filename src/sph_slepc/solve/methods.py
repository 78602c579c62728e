"""The eigensolver methods by name, and the policy that picks them (plain Python and NumPy, no
PETSc): the methods a case may name, their SLEPc options, which of them are Davidson solves
started from the box's modes or preconditioned, how many eigenvalues and how large a search
space each solve takes, the choice of ``auto`` from the particle set and Eq. (36), and the
decision, from the case and the user's PETSc options alone, of the matrix their multigrid is
built from.  Shared by the solve (``solve/petsc/extremes.py``, ``pipeline.py``) and the plan made
before it (``solve/plan.py``)."""
from __future__ import annotations

import numpy as np

from ..theory import condition_number_eq36

LAMBDA_MIN_METHODS = ("auto", "lanczos", "krylovschur", "gd-gamg", "gd-hypre", "davidson-hypre", "davidson-gamg")
LAMBDA_MAX_METHODS = ("auto", "lanczos", "krylovschur")
#: ``lambda_min_method: auto`` takes davidson-hypre above this condition number (by dimension)
#: estimated by Eq. (36), Krylov–Schur below it: measured crossovers (jittered, tol 1e-6, 2 ranks,
#: 2026-12-16, `benchmarks/lambda_min.py`, medians of 3 and 2 alternating rounds) in 2-D between
#: n = 60 (κ ≈ 160: davidson-hypre 1.14× Krylov–Schur's time) and n = 100 (κ ≈ 440: 0.53×), in
#: 3-D between n = 20 (κ ≈ 18: 1.66×) and n = 30 (κ ≈ 40: 0.42×), where the products cost 5
#: times more; 1-D, not measured, as 2-D.  See docs/performance.md, "Scale", and docs/solvers.md.
DAVIDSON_ABOVE_KAPPA = {1: 200.0, 2: 200.0, 3: 25.0}
#: Search space of the λ_min solve when ``solve.lambda_min_ncv`` is 0: Krylov–Schur 32 (2-D
#: N = 360 000: 21 s against 33 s with SLEPc's 16); a Davidson solve 12 (its basis and work
#: vectors are about 4 ncv vectors: jittered, gd-hypre, against 16: 2-D N = 10⁶ tol 1e-6 λ_min
#: 14.5-14.9 s, 36 iterations, peak 1.02-1.05 GiB a rank against 14.7-15.2 s, 30, 1.09-1.10 GiB;
#: N = 250 000 the same time, 0.335 against 0.356 GiB; N = 90 000 tol 1e-8 the same; with 32:
#: 1.41 GB against 1.24 with 16).  Every solve takes at least 2 nev + 2, so 16 in 3-D (nev 7):
#: 3-D N = 10⁶ at 14 took 44 iterations, λ_min 93 s, against 37 and 81 s at 16.
LAMBDA_MIN_NCV = {"krylovschur": 32, "gd-hypre": 12, "gd-gamg": 12, "davidson-hypre": 12, "davidson-gamg": 12}


def lambda_min_ncv(method: str, asked: int = 0) -> int:
    """``asked``, or ``LAMBDA_MIN_NCV`` of the λ_min method (32 for any other)."""
    return asked or LAMBDA_MIN_NCV.get(method, 32)


#: PETSc options of the SLEPc λ_min methods (``-lambda_min_st_pc_hypre_boomeramg_*`` and the
#: like on the command line override them).  BoomerAMG with HMIS coarsening, ext+i interpolation
#: and at most 4 weights a row: on 2-D N = 10⁶ jittered its V-cycle costs half of PETSc's default
#: (Falgout, classical) for the same Davidson iterations (measured: λ_min 44 s against 82 s);
#: smoothing without CF-relaxation keeps the iterations and cheapens the cycle (docs/solvers.md).
SLEPC_OPTIONS = {
    "krylovschur": {"eps_type": "krylovschur"},
    "gd-gamg": {"eps_type": "gd", "st_pc_type": "gamg"},
    "gd-hypre": {"eps_type": "gd", "st_pc_type": "hypre", "st_pc_hypre_type": "boomeramg",
                 "st_pc_hypre_boomeramg_coarsen_type": "HMIS", "st_pc_hypre_boomeramg_interp_type": "ext+i",
                 "st_pc_hypre_boomeramg_P_max": "4",
                 "st_pc_hypre_boomeramg_relax_type_down": "SOR/Jacobi",
                 "st_pc_hypre_boomeramg_relax_type_up": "backward-SOR/Jacobi",
                 "st_pc_hypre_boomeramg_no_CF": "true"},
}
#: λ_min methods by the project's own preconditioned Davidson (``solve/petsc/davidson.py``: K⁻¹ r once a
#: step, no Olsen projector) and their SLEPc counterpart, the same preconditioner in SLEPc's GD,
#: which a command-line ``-eps_type`` turns them into.
SLEPC_COUNTERPART = {"davidson-hypre": "gd-hypre", "davidson-gamg": "gd-gamg"}
#: The options of their preconditioner: the counterpart's multigrid, under the same prefix
#: (``-lambda_min_st_pc_*``), as a ``preonly`` solve.
OWN_DAVIDSON = {
    own: {"st_ksp_type": "preonly", **{k: v for k, v in SLEPC_OPTIONS[slepc].items() if k.startswith("st_")}}
    for own, slepc in SLEPC_COUNTERPART.items()
}
#: SLEPc solvers that search the whole starting space (not only its first vector).
DAVIDSON = ("gd", "jd", "lobpcg")
#: λ_min methods with a preconditioner (built from ``solve_extremes``' ``preconditioner_mat``).
PRECONDITIONED = tuple(m for m, o in SLEPC_OPTIONS.items() if "st_pc_type" in o) + tuple(OWN_DAVIDSON)
#: λ_min methods started from the box's lowest modes.
STARTED_FROM_BOX_MODES = (tuple(m for m, o in SLEPC_OPTIONS.items() if o["eps_type"] in DAVIDSON)
                          + tuple(OWN_DAVIDSON))

#: P_ρ is used only when it keeps at least this share of every particle's diagonal (a sparse
#: disordered set can leave a particle with few pairs within ρ, P_ρ then near singular there).
MIN_KEPT_DIAGONAL = 0.5


def preconditioner_radius(case, method: str, kernel, petsc_options: dict | None) -> float | None:
    """ρ of P_ρ, the matrix the λ_min multigrid is built from: the radius within which the pairs
    carry ``solve.lambda_min_pc_moment`` of -L's long-wave moment (``Kernel.radius_keeping_moment``);
    None (the multigrid built from -L itself) when that is 1, when λ_min's ``method`` has no
    multigrid, or when the command line hands λ_min to another eigensolver or preconditioner."""
    if not case.solve.extremes or case.solve.lambda_min_pc_moment >= 1.0:
        return None
    if method not in PRECONDITIONED:
        return None
    user = petsc_options or {}
    eps_type = user.get("lambda_min_eps_type", user.get("eps_type", "gd"))
    st_type = user.get("lambda_min_st_type", user.get("st_type", "precond"))
    if eps_type not in DAVIDSON or st_type != "precond":
        return None
    return kernel.radius_keeping_moment(case.solve.lambda_min_pc_moment)


#: The method of both ends of a non-symmetric operator (``solve/petsc/nonsymmetric.py``).
NONSYMMETRIC = "nonsymmetric"


def is_symmetric(particles) -> bool:
    """Whether the operator of the set is symmetric: all but extrapolated walls (their rows take
    the wall pressures as Shepard averages of the fluid: ``operator/walls.py``)."""
    if getattr(particles, "symmetric", None) is False:  # a user's matrix, once read
        return False
    walls = getattr(particles, "walls", None)
    return walls is None or walls.model != "extrapolated"


def lambda_min_method(case, kernel) -> tuple[str, str]:
    """The λ_min method of the case, ``auto`` resolved from κ estimated by Eq. (36),
    ``κ ≈ F∞ (L/(2πσ))²`` with L the longest side of the particle set: Krylov–Schur below
    ``DAVIDSON_ABOVE_KAPPA`` of the set's dimension, davidson-hypre (the project's Davidson,
    ``solve/petsc/davidson.py``, preconditioned by BoomerAMG, whose iterations hardly grow with N) above."""
    method = case.solve.lambda_min_method
    if not is_symmetric(case.particles):
        return NONSYMMETRIC, ("a non-symmetric operator (extrapolated walls): the eigenvalues of extreme magnitude "
                              "and the singular values (solve/petsc/nonsymmetric.py)")
    if method != "auto":
        return method, "as the case asks"
    if getattr(case.particles, "is_matrix", False):
        return "krylovschur", "a user's matrix (no box modes, no multigrid matrix)"
    spacing = case.particles.spacing
    longest = float(np.max(case.particles.extent))
    if not longest > 0.0:  # a single particle, or all at one point
        return "krylovschur", "the set has no extent"
    kappa = condition_number_eq36(kernel, longest / spacing, spacing)
    if not case.particles.periodic:  # the lowest mode is a half wave: λ_min ≈ (π/L)² (Neumann), d (π/L)² (Dirichlet)
        kappa *= 4.0 / (case.particles.dim if case.surface.dirichlet else 1.0)
    threshold = DAVIDSON_ABOVE_KAPPA[case.particles.dim]
    method = "davidson-hypre" if kappa > threshold else "krylovschur"
    half_wave = "" if case.particles.periodic else ", λ_min of a half wave"
    return method, f"κ ≈ {kappa:.3g} by Eq. (36){half_wave} ({'above' if method == 'davidson-hypre' else 'below'} {threshold:g})"


def lambda_min_nev(particles, method: str) -> int:
    """Eigenvalues the λ_min solve converges: 2d + 1, the lowest shell of a periodic box
    (2d-fold; disorder splits it into a near-degenerate cluster) and one beyond it, for a
    Davidson solve started from the box's lowest modes (the gap of the cluster's error estimate,
    ``cluster_temple_estimate``) and on a perfect periodic lattice (past the exactly degenerate
    shell); for Krylov–Schur on other sets 2 (the nearest member of the split shell is the gap
    of its estimate)."""
    if method in STARTED_FROM_BOX_MODES or particles.is_perfect_periodic_lattice:
        return 2 * particles.dim + 1
    return 2


def lambda_max_nev(particles) -> int:
    """Eigenvalues the SLEPc λ_max solve converges: 2d + 1 on a perfect periodic lattice (its
    top is a plateau of exactly degenerate values), 3 elsewhere (the nearest distinct value past
    a pair that a symmetry of the set can leave; measured on a jittered 3-D N = 125 000 set: the
    same λ_max in 5 iterations against 12 with 2d + 1 = 7, whole run 35 s against 55 s).  A series'
    snapshot whose previous top two values were separated is solved for those 2 first
    (``pipeline._reduced_top``)."""
    return 2 * particles.dim + 1 if particles.is_perfect_periodic_lattice else 3


def lambda_max_method(case) -> tuple[str, str]:
    """λ_max: ``auto`` is the unrestarted Lanczos run on a perfect periodic lattice (the top of
    its spectrum is a plateau of exactly degenerate or well-resolved values, where Ritz values
    converge long before residuals) and on a strongly jittered lattice (random displacements of
    at least 0.1 δr split the top into simple values far apart: the gap of the estimate is
    honest), and on a perfect free-surface lattice in 2-D or 3-D whose box has the lattice's own
    symmetry (square, cubic, bcc, fcc: the near-top values are exactly degenerate or apart; a
    lattice with wall particles as unknowns on some faces only is not, ``has_box_symmetry``: its
    top had pairs 3e-9 apart, relative, and Lanczos errors up to 295 times its estimate);
    Krylov–Schur for the 3 largest eigenvalues elsewhere (weak disorder, a hexagonal lattice in
    its rectangular box, a 1-D line's two ends and particle sets with structure leave
    near-degenerate pairs or clusters at the top that a single Ritz value cannot resolve:
    docs/solvers.md §3); on a set that is not a lattice its estimate is the residual alone
    (``solve_extremes``' ``residual_bound``).  On perfect lattices only with the Wendland kernels:
    the splines' and the Gaussian's F2 peaks inside the zone, the top is a cluster of near-equal
    values, and Lanczos was up to 50 times its estimate there (quintic spline, 3-D n = 12, free
    surface; 1.9 times on a periodic 24² lattice), against at most 0.07 for Wendland C2, C4, C6."""
    p = case.particles
    if not is_symmetric(p):
        return NONSYMMETRIC, "with lambda_min"
    if case.solve.lambda_max_method != "auto":
        return case.solve.lambda_max_method, "as the case asks"
    wendland = case.kernel.name.startswith("wendland")
    if p.is_perfect_periodic_lattice and wendland:
        return "lanczos", "a perfect periodic lattice"
    if p.is_strongly_jittered:
        return "lanczos", f"a lattice jittered by {p.jitter:g} δr"
    if p.is_perfect_lattice and not wendland:
        return "krylovschur", (f"a perfect lattice with the {case.kernel.name} kernel (λ_max inside the zone: a "
                               "cluster of near-equal values at the top)")
    if p.is_perfect_lattice and p.dim >= 2 and p.packing != "hexagonal":
        if getattr(p, "has_box_symmetry", True):
            return "lanczos", f"a perfect free-surface {p.packing} lattice (a box of its own symmetry)"
        return "krylovschur", "a perfect lattice with wall particles on some faces only (not a box of its own symmetry)"
    if p.is_lattice:
        return "krylovschur", "a weakly jittered, hexagonal or 1-D free-surface lattice, or one with perfect wall particles"
    return "krylovschur", "not a lattice: certified by the residual alone"
