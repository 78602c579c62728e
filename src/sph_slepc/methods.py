"""The eigensolver methods by name, as plain data (no PETSc): their SLEPc options, which of them
are Davidson solves started from the box's modes or preconditioned, and the decision, from the
case and the user's PETSc options alone, of the matrix their multigrid is built from.  Shared by
the solve (``petsc/extremes.py``, ``pipeline.py``) and the plan made before it (``plan.py``)."""
from __future__ import annotations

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
#: λ_min methods by the project's own preconditioned Davidson (``petsc/davidson.py``: K⁻¹ r once a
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
