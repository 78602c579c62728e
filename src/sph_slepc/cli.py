"""The command line: ``python -m sph_slepc CASE.yaml [options]`` runs a case; the subcommands of
``COMMANDS`` (``theory``, ``compare``, ``stress``, ``series``, ``paper``) live with their stage and are
found through that table, so nothing imports this module.  The only module that touches
``COMM_WORLD``.

Exit status: 0 done (also a ``--dry-run`` whose plan fits, ``--help``, ``--version``); 1 an
eigensolver did not converge, or its error estimate stayed above ``solve.tol``, or PETSc failed
while running (SLEPc's reason or the estimate named; no results file written, an earlier one left
as it was); 2 bad input (the case file, the command line or a PETSc option: one line on stderr
naming the file, the key and what is allowed; nothing computed), or a run whose estimated memory
exceeds what this machine has; 130 interrupted (Ctrl-C; no results written).
"""
from __future__ import annotations

import difflib
import importlib
import os
import sys

from . import __version__
from .arguments import UsageError, fail, petsc_error_message, progress_seconds, scan_options, split_petsc_options
from .runtime import set_environment_defaults

#: The subcommands: name -> (module with ``main(argv) -> exit status``, usage, what it does).
COMMANDS = {
    "theory": ("sph_slepc.theory.command", "theory --dim D --n N --kernel NAME --h-over-dr H [--packing P] [--json]",
               "the theory alone for a perfect periodic lattice of spacing δr = 1 (no matrix, instant)"),
    "compare": ("sph_slepc.output.compare", "compare A.h5 B.h5 [...] [--labels a,b,...] [--output STEM]",
                "several results files side by side: spectra, distributions and a table"),
    "stress": ("sph_slepc.studies.stress", "stress [--quick] [--output DIR]",
               "the stress suite, every probe against an independent reference"),
    "series": ("sph_slepc.studies.series", "series CASE.yaml [--resume] [--on-error stop|skip] [--cold] [--output FILE] "
               "[PETSc options]", "a run per snapshot file of particles.path (a glob or a folder), one series file"),
    "paper": ("sph_slepc.studies.paper", "paper [--cases DIR] [--output DIR] [--quick]",
              "the reference paper's §4, case by case, against its statements"),
}
#: The options of a run, with the number of values each takes.
RUN_OPTIONS = {"--output": 1, "--quiet": 0, "--dry-run": 0, "--progress": 1, "--ranks": 1,
               "--network-latency": 1, "--network-bandwidth": 1}
#: The options that only plan (they need --dry-run).
PLAN_OPTIONS = ("--ranks", "--network-latency", "--network-bandwidth")

HELP = """usage: python -m sph_slepc CASE.yaml [--output FILE] [--quiet] [--dry-run [--ranks P]] [--progress SECONDS] [PETSc options]
       python -m sph_slepc COMMAND [ARGS...]      (COMMAND --help for its own options)
       python -m sph_slepc --help | --version
       mpiexec -n RANKS python -m sph_slepc ...   (the same answers on any number of ranks)

Extreme eigenvalues (λ_min past the constant mode, λ_max), condition number κ, spectrum and its
density of minus the SPH Laplacian of a particle set, with PETSc/SLEPc, beside the exact and
approximate theory.

Run a case:
  CASE.yaml            the case file (YAML): particles, kernel, what to solve, what to write.
                       Every key, its default and what it allows: docs/case-file.md
  --output FILE        write the results (HDF5) to FILE instead of the case's output.file
  --quiet              print only errors
  --dry-run            print the plan (stages, methods, memory and time a rank, whether it fits
                       this machine) and compute nothing
  --ranks P            with --dry-run: the plan for P ranks and the scaling model's prediction
                       (seconds per stage and whole, memory a rank, parallel efficiency against
                       1 rank, PETSc's index limit on P ranks; docs/cluster.md)
  --network-latency S, --network-bandwidth B/S
                       the model's network: latency α in seconds (default 2e-6) and bandwidth β in
                       bytes a second (default 1e10: InfiniBand HDR100)
  --progress SECONDS   during long eigen-solves, a line with the error estimate and the time left
                       at most every SECONDS (default 10; 0: at every check; off: never)
  PETSc options        -eps_*, -st_*, -ksp_*, -pc_*, -bv_*, ... apply to every eigen-solve; the
                       prefixed -lambda_min_* and -lambda_max_* to one; both win over the case file

Commands:
""" + "".join(f"  {name:<9}{what}\n           python -m sph_slepc {usage}\n"
              for name, (_, usage, what) in COMMANDS.items()) + """
Exit status: 0 done; 1 an eigensolver did not converge or its error estimate stayed above
solve.tol (no results written); 2 bad input or a run that cannot fit in memory (one line on
stderr); 130 interrupted.  Documentation: README.md and docs/ in the source tree."""


class _Run:
    """The parsed arguments of a run."""

    def __init__(self, case: str):
        self.case, self.output, self.quiet, self.dry_run = case, None, False, False
        self.progress: float | None = 10.0
        self.petsc: list[str] = []
        self.ranks: int | None = None  # --dry-run --ranks P: plan for P ranks
        self.network: dict = {}  # the model's alpha, beta


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {close[0]}?)" if close else ""


def parse_args(argv: list[str]) -> _Run:
    """The arguments of a run: the case file, the run's options (``RUN_OPTIONS``, ``--x=value``
    too) and PETSc options (``-eps_tol 1e-8``), checked before any heavy work."""
    first = argv[0]
    if first.startswith("-"):
        raise UsageError(f"a case file comes first, not {first!r}{_suggest(first, ['--help', '--version'])} "
                         "(python -m sph_slepc --help)")
    if not os.path.exists(first) and not first.endswith((".yaml", ".yml")) and _suggest(first, COMMANDS):
        raise UsageError(f"{first}: no such case file or command{_suggest(first, COMMANDS)}")
    run = _Run(first)
    run.petsc = scan_options(argv[1:], RUN_OPTIONS, lambda word, value: _set(run, word, value),
                             lambda word: f"unknown option {word}{_suggest(word, RUN_OPTIONS)} (PETSc options take "
                                          "one dash: -eps_tol 1e-8)")
    given = (run.ranks is not None, "alpha" in run.network, "beta" in run.network)
    planning = [option for option, here in zip(PLAN_OPTIONS, given) if here]
    if planning and not run.dry_run:
        raise UsageError(f"{planning[0]} plans a run and needs --dry-run (to run on P ranks: mpiexec -n P "
                         "python -m sph_slepc CASE.yaml)")
    return run


def _set(run: _Run, option: str, value: str | None) -> None:
    if option == "--output":
        run.output = value
    elif option == "--quiet":
        run.quiet = True
    elif option == "--dry-run":
        run.dry_run = True
    elif option == "--ranks":
        if not (value.isdigit() and int(value) >= 1):
            raise UsageError(f"--ranks: a whole number of ranks ≥ 1, not {value!r}")
        run.ranks = int(value)
    elif option in ("--network-latency", "--network-bandwidth"):
        try:
            number = float(value)
        except ValueError:
            number = -1.0
        if not (number > 0.0 and number < float("inf")):
            unit = "seconds" if option == "--network-latency" else "bytes a second"
            raise UsageError(f"{option}: {unit} (a number > 0), not {value!r}")
        run.network["alpha" if option == "--network-latency" else "beta"] = number
    else:
        run.progress = progress_seconds(value)


def main(argv: list[str]) -> int:
    if not argv:
        print(HELP, file=sys.stderr)
        return 2
    if argv[0] in ("-h", "--help", "help"):
        print(HELP)
        return 0
    if argv[0] == "--version":
        print(f"sph_slepc {__version__}")
        return 0
    if argv[0] in COMMANDS:
        return importlib.import_module(COMMANDS[argv[0]][0]).main(argv[1:])
    try:
        args = parse_args(argv)
    except UsageError as exc:
        if _launcher_rank() == 0:  # under mpiexec: one line, not one a rank
            print(f"sph_slepc: {exc}", file=sys.stderr)
        return 2
    case_path, output, quiet, petsc_args, dry_run = args.case, args.output, args.quiet, args.petsc, args.dry_run

    import petsc4py

    petsc4py.init([sys.argv[0]] + petsc_args)
    from mpi4py import MPI
    from petsc4py import PETSc

    comm = MPI.COMM_WORLD
    from .config import CaseError, check_output_writable, check_particles, load_case

    try:
        case = load_case(case_path, output)
        check_particles(case)
        check_output_writable(case)
    except CaseError as exc:
        return fail(comm, f"{exc}", 2)

    from .pipeline import NotConvergedError, run_case
    from .output.results import write_results

    fits = _check_plan(case, comm, dry_run, split_petsc_options(petsc_args), args.ranks, args.network)
    if dry_run or not fits:
        return 0 if fits else 2

    from .solve.petsc.extremes import SolverOptionError

    try:
        results = run_case(case, comm, split_petsc_options(petsc_args), quiet=quiet,
                           progress_seconds=args.progress)
    except SolverOptionError as exc:
        return fail(comm, f"{case.path}: {exc}; no results written", 2)
    except CaseError as exc:  # found by a stage (e.g. a free surface with no particle on it)
        return fail(comm, f"{exc}; no results written", 2)
    except KeyboardInterrupt:
        print(f"sph_slepc: {case.path}: interrupted; no results written", file=sys.stderr)
        return 130
    except NotConvergedError as exc:
        return fail(comm, f"{case.path}: {exc}; no results written", 1)
    except PETSc.Error as exc:  # e.g. -eps_type nonsense: PETSc's own last line, not a traceback
        message, status = petsc_error_message(exc)
        return fail(comm, f"{case.path}: {message}; no results written", status)
    if comm.rank == 0:
        write_results(results, case.output.file)
        if not quiet:
            print(f"results written to {case.output.file}", flush=True)
        figures = []
        if case.output.plots:
            from .output.plots import write_plots

            figures = write_plots(case.output.file)
            for path in figures:
                if not quiet:
                    print(f"plot written to {path}", flush=True)
        if case.output.report:
            from .output.report import write_report

            path = write_report(case.output.file, figures)
            if not quiet:
                print(f"report written to {path}", flush=True)
        if case.output.eigenvectors:
            from .output.paraview import write_modes

            path = write_modes(case.output.file)
            if not quiet:
                print(f"eigenmodes for ParaView written to {path}", flush=True)
    comm.Barrier()
    return 0


def _launcher_rank() -> int:
    """This process's rank as the MPI launcher tells it (before MPI is initialised), 0 alone."""
    for key in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK", "MV2_COMM_WORLD_RANK"):
        if os.environ.get(key, "").isdigit():
            return int(os.environ[key])
    return 0


def _check_plan(case, comm, dry_run: bool, petsc_options: dict, ranks: int | None = None,
                network: dict | None = None) -> bool:
    """Print the plan (``--dry-run``; with ``ranks``, for that many ranks, and the scaling model's
    prediction on ``network``) or refuse, in one line, a run whose estimated memory exceeds what
    this machine has or whose indices PETSc's integers cannot hold (``solve/petsc/limits.py``);
    True when the run may go on."""
    import numpy as np
    from petsc4py import PETSc

    from .solve.petsc.limits import node_fit, plan_of, refusal

    if getattr(case.particles, "is_matrix", False):  # its size is the file's: no plan of the assembly
        if dry_run and comm.rank == 0:
            print(f"plan: a user's matrix of N = {case.particles.n_particles} rows, read as it is: no plan")
        return True
    plan, kernel, methods = plan_of(case, ranks or comm.size, petsc_options)
    if not dry_run:
        problem = refusal(plan, comm)
        if problem:
            fail(comm, f"{case.path}: {problem}", 2)
        return not problem
    here, _, limit, fits = node_fit(plan, comm)
    if comm.rank == 0:
        print("\n".join(plan.lines()))
        indices = plan.index_problem(int(np.iinfo(PETSc.IntType).max))
        if indices:
            print(f"  PETSc's indices: {indices}")
        if ranks is not None:
            _print_model(case, kernel, ranks, methods, petsc_options, network or {}, indices)
        elif limit is not None:
            print(f"  this machine: {limit / 2**30:.2f} GiB available for {here} rank(s): "
                  f"{'fits' if fits else 'does not fit'}")
    return True


def _print_model(case, kernel, ranks: int, methods: dict, petsc_options: dict, network: dict, indices) -> None:
    """The scaling model's prediction of ``case`` on ``ranks`` ranks (``solve.scaling_model``)."""
    import numpy as np
    from petsc4py import PETSc

    from .solve.scaling_model import Network, lines, predict

    index_max = int(np.iinfo(PETSc.IntType).max)
    if not indices:
        print(f"  PETSc's indices: the {8 * np.dtype(PETSc.IntType).itemsize}-bit indices of this PETSc hold "
              f"the run on {ranks} rank(s)")
    net = Network(**network)
    one = predict(case, kernel, 1, methods, net, petsc_options, index_max)
    print("\n".join(lines(predict(case, kernel, ranks, methods, net, petsc_options, index_max), one, net)))


def entry_point() -> None:
    """The ``sph-slepc`` console script: ``python -m sph_slepc`` (the process defaults before NumPy's
    import, ``runtime.set_environment_defaults``, then ``main``)."""
    set_environment_defaults()
    sys.exit(main(sys.argv[1:]))
