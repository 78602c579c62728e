"""A run from Python: ``run(particles, ...)`` makes the case of its arguments, validates it as a
case file is (``config.case_from_mapping``), runs ``pipeline.run_case`` on the communicator given
and returns a ``Result``."""
from __future__ import annotations

import sys
from dataclasses import dataclass, replace

import numpy as np

from ..config import CaseError, case_from_mapping, check_particles
from ..output.results import Results, write_results
from .sets import ParticleSpec


@dataclass(frozen=True)
class Eigenvalue:
    """One extreme eigenvalue as solved: its value, error estimates (absolute and relative),
    the method, the iterations, products and the residual (``solver/<name>`` of the results file)."""

    value: float
    error_estimate: float
    relative_error_estimate: float
    method: str
    iterations: int
    matvecs: int
    residual_norm: float
    converged_reason: str
    seconds: float

    @classmethod
    def of(cls, solve: dict | None, value: float) -> Eigenvalue | None:
        if not solve:
            return None
        return cls(float(np.real(value)), solve["error_estimate"], solve["relative_error_estimate"], solve["method"],
                   solve["iterations"], solve.get("matvecs", -1), solve["residual_norm"], solve["converged_reason"],
                   solve.get("seconds", float("nan")))


@dataclass
class Result:
    """What a run found.  ``lambda_min``/``lambda_max`` are None when no eigenvalue was solved
    (the theory answered, or only the full spectrum was asked: then ``eigenvalues``);
    ``preconditioned`` maps each preconditioner to its study (κ of M⁻¹(−L), the CG iterations of
    the PPE, ...); ``results`` is everything, as the results file holds it."""

    condition_number: float
    condition_number_error_estimate: float
    lambda_min: Eigenvalue | None
    lambda_max: Eigenvalue | None
    n_particles: int
    eigenvalues: np.ndarray | None
    preconditioned: dict
    theory: dict | None
    timings: dict
    results: Results
    condition_number_2: float = float("nan")  # a non-symmetric operator's σ_max/σ_min
    values_from: str = "numerical"
    warm_started: int = 0  # in a series: the earlier snapshots its solves started from (0 cold, 1, 2)
    kappa_lower_bound: float = float("nan")  # κ ≥ this from one particle's or group's indicator
    n_detached: int = 0  # the particles of a nearly detached particle or group (0: none warned about)

    def write(self, path: str) -> None:
        """The results file (HDF5, docs/results-file.md), as the command line writes it; call it
        on one rank (e.g. ``if comm.rank == 0``)."""
        write_results(self.results, path)


def _petsc():
    """PETSc, initialised without the process's command line (a notebook's is not PETSc's)."""
    if "petsc4py.PETSc" not in sys.modules:
        import petsc4py

        petsc4py.init([sys.argv[0] if sys.argv and sys.argv[0] else "python"])
    from petsc4py import PETSc

    return PETSc


def make_case(particles: ParticleSpec, kernel: str = "wendland-c2", h_over_dr: float = 2.0, theory: str = "auto",
              name: str = "python", **solve):
    """The validated ``Case`` of ``run``'s arguments (``config.case_from_mapping``; files read now)."""
    if not isinstance(particles, ParticleSpec):
        raise CaseError(f"particles: from_arrays(...), from_file(...) or lattice(...), not {type(particles).__name__}")
    data = {"name": name, "particles": dict(particles.section), "kernel": {"name": kernel, "h_over_dr": h_over_dr},
            "solve": solve, "theory": theory,
            "output": {"file": f"{name}.h5", "plots": False, "report": False}}
    case = case_from_mapping(data, path="<python>", arrays=particles.arrays)
    check_particles(case)
    return case


def run(particles: ParticleSpec, kernel: str = "wendland-c2", h_over_dr: float = 2.0, *, comm=None,
        petsc_options: dict | None = None, theory: str = "auto", name: str = "python", quiet: bool = True,
        eigenvectors: bool = False, **solve) -> Result:
    """λ_min, λ_max and κ of −L (Eqs. (1)-(3)) of ``particles`` with ``kernel`` at ``h_over_dr``,
    on ``comm`` (default ``COMM_SELF``; collective).  ``solve`` are the ``solve`` keys of a case
    file (``tol``, ``spectrum``, ``preconditioners``, ``lambda_min_method``, ...);
    ``petsc_options`` ({"eps_ncv": "64", "lambda_max_eps_view": ""}) win over them, as on the
    command line; ``quiet=False`` prints the run's log (rank 0); ``eigenvectors`` keeps the
    extreme modes (``result.results.eigenvectors``, rank 0)."""
    return _run_one(particles, kernel, h_over_dr, comm, petsc_options, theory, name, quiet, eigenvectors, solve)[0]


def run_series(snapshots, kernel: str = "wendland-c2", h_over_dr: float = 2.0, *, comm=None,
               petsc_options: dict | None = None, theory: str = "auto", name: str = "python", quiet: bool = True,
               warm: bool = True, **solve) -> list[Result]:
    """``run`` of each particle set of ``snapshots`` (an iterable of ``ParticleSpec``, in time
    order: a simulation's outputs as they come), with the same arguments; with ``warm`` each
    snapshot's solves start from the previous ones' eigenvectors (``Result.warm_started``: 0, 1 or
    2), mapped by identity (``from_arrays(identity=...)``, a file's ``gid``/``Idp``), else by
    position: the ``series`` command's runs (docs/series.md), every value still certified on the
    snapshot's own matrix.  Collective on ``comm``."""
    results, carried = [], None
    for k, particles in enumerate(snapshots):
        result, r = _run_one(particles, kernel, h_over_dr, comm, petsc_options, theory, f"{name}-{k}", quiet, False,
                             solve, warm=carried, carry=warm)
        carried = r.carried if warm else None
        r.carried = None  # held here, not in the result handed back
        results.append(result)
    return results


def _run_one(particles, kernel, h_over_dr, comm, petsc_options, theory, name, quiet, eigenvectors, solve,
             warm=None, carry=False) -> tuple[Result, Results]:
    _petsc()
    from mpi4py import MPI

    from ..pipeline import run_case

    case = make_case(particles, kernel, h_over_dr, theory, name, **solve)
    if eigenvectors:
        case = replace(case, output=replace(case.output, eigenvectors=True))
    comm = MPI.COMM_SELF if comm is None else comm
    options = {str(k).lstrip("-"): str(v) for k, v in (petsc_options or {}).items()}
    r = run_case(case, comm, options, quiet=quiet, progress_seconds=None, warm=warm, carry=carry)
    return Result(
        condition_number=r.condition_number, condition_number_error_estimate=r.condition_number_error_estimate,
        lambda_min=Eigenvalue.of(r.solves.get("lambda_min"), r.lambda_min),
        lambda_max=Eigenvalue.of(r.solves.get("lambda_max"), r.lambda_max),
        n_particles=r.n_particles, eigenvalues=r.eigenvalues, preconditioned=dict(r.preconditioned),
        theory=r.theory, timings=dict(r.timings), results=r, condition_number_2=r.condition_number_2,
        values_from=r.values_from, warm_started=int(r.warm_started), kappa_lower_bound=float(r.kappa_lower_bound),
        n_detached=int(r.n_detached),
    ), r


__all__ = ["Eigenvalue", "Result", "make_case", "run", "run_series"]
