"""A series of snapshots: ``python -m sph_slepc series CASE.yaml [options] [PETSc options]``.

The case's ``particles.path`` (kind: file) names the snapshot files: a glob, a folder or one
file (``particles/sequences.py`` finds and orders them).  Each snapshot is a run of its own, by
the same code path as ``python -m sph_slepc CASE.yaml`` with that file as particles.path
(``config.load_case(..., snapshot=FILE)``, ``check_particles``, ``pipeline.run_case``), so its
numbers are that run's.  One line a snapshot as it finishes; after every snapshot rank 0 writes
the whole series file (temporary file, renamed: a kill loses at most the running snapshot), then,
at the end, its plots and report (``output/series.py``).

Options: ``--output FILE``, ``--quiet``, ``--verbose`` (each run's own lines too), ``--progress
SECONDS`` (with ``--verbose``), ``--resume`` (skip the snapshots the series file has, by source
file; refused when the file's case text is not this case's), ``--on-error stop|skip`` (a bad
snapshot or one whose solve did not converge: stop, or record it in the file and go on),
``--cold`` (no warm starts: each snapshot's solves start from scratch).

Exit status: 0 done (also with snapshots skipped by ``--on-error skip``: the file and the last
line name them); 1 a solve did not converge (``stop``); 2 bad input (the case, the command line,
a snapshot with ``stop``); 130 interrupted (Ctrl-C or SIGTERM).  The snapshots finished stay in
the file in every case.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..arguments import UsageError, fail, petsc_error_message, progress_seconds, scan_options, split_petsc_options

PROG = "python -m sph_slepc series"
#: The name its one-line errors start with.
PROGRAM = "sph_slepc series"
#: The options of a series, with the number of values each takes.
OPTIONS = {"--output": 1, "--quiet": 0, "--verbose": 0, "--progress": 1, "--resume": 0, "--on-error": 1, "--cold": 0}
ON_ERROR = ("stop", "skip")
USAGE = f"""usage: {PROG} CASE.yaml [--output FILE] [--resume] [--on-error stop|skip] [--cold]
                                [--quiet] [--verbose] [--progress SECONDS] [PETSc options]

Runs the case once per snapshot file of its particles.path (kind: file): a glob (run/*.hdf5), a
folder (PySPH output, DualSPHysics Part_*.vtk, SPHinXsys .vtp) or one file, relative to the case
file, in time order (the t the files state, else the numbers in their names).  One HDF5 file for
the series (output.file or --output), rewritten after every snapshot; plots and a report at the
end (output.plots, output.report).

  --output FILE          the series file (default: the case's output.file)
  --resume               go on with an existing series file of this case: the snapshots it has are
                         skipped (refused when its case text differs)
  --on-error stop|skip   a bad snapshot or one that does not converge: stop (default; exit 2, or 1
                         for non-convergence) or skip it (recorded in the file with its reason)
  --cold                 no warm starts: every snapshot's solves start from scratch
  --quiet                only errors;  --verbose: each run's own lines too
  --progress SECONDS     with --verbose: a line during long eigen-solves at most every SECONDS (off)
  PETSc options          as for a run (-eps_*, -lambda_min_*, ...)

Exit status: 0 done; 1 a solve did not converge (stop); 2 bad input; 130 interrupted. The
finished snapshots stay in the file. docs/series.md"""


@dataclass
class SeriesArgs:
    """The parsed command line of a series."""

    case: str
    output: str | None = None
    quiet: bool = False
    verbose: bool = False
    progress: float | None = 10.0
    resume: bool = False
    on_error: str = "stop"
    cold: bool = False
    petsc: list = field(default_factory=list)


def parse_args(argv: list[str]) -> SeriesArgs:
    """The case file, the options of ``OPTIONS`` (``--x=value`` too) and PETSc options; UsageError
    (one line) otherwise."""
    if not argv or argv[0].startswith("-"):
        raise UsageError(f"a case file comes first{f', not {argv[0]!r}' if argv else ''} ({PROG} --help)")
    args = SeriesArgs(argv[0])
    args.petsc = scan_options(argv[1:], OPTIONS, lambda word, value: _set(args, word, value),
                              lambda word: f"unknown option {word} (series options: {', '.join(OPTIONS)}; PETSc "
                                           "options take one dash: -eps_tol 1e-8)")
    return args


def _set(args: SeriesArgs, option: str, value: str | None) -> None:
    if option == "--on-error":
        if value not in ON_ERROR:
            raise UsageError(f"--on-error: stop or skip, not {value!r}")
        args.on_error = value
    elif option == "--progress":
        args.progress = progress_seconds(value)
    elif option == "--output":
        args.output = value
    else:
        setattr(args, option[2:], True)


def main(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    try:
        args = parse_args(argv)
    except UsageError as exc:
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:
            print(f"{PROGRAM}: {exc}", file=sys.stderr, flush=True)
        return 2
    import petsc4py

    petsc4py.init([sys.argv[0]] + args.petsc)
    from mpi4py import MPI

    previous = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return run_series(args, MPI.COMM_WORLD)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class _Stop(Exception):
    """The series ends here with ``status`` after ``message`` (the finished snapshots written)."""

    def __init__(self, message: str, status: int):
        super().__init__(message)
        self.status = status


def run_series(args: SeriesArgs, comm, after_snapshot=None) -> int:
    """Run the series of ``args.case`` on ``comm`` (collective); the exit status.  ``after_snapshot``
    (index) is called on every rank once a snapshot is finished and written (tests interrupt there)."""
    from ..config import CaseError, check_output_writable, load_case, series_snapshots
    from ..output.series import Series
    from ..pipeline import Reporter

    try:
        snaps = series_snapshots(args.case)
        first = load_case(args.case, args.output, snapshot=snaps.files[0])
        check_output_writable(first)
    except CaseError as exc:
        return fail(comm, str(exc), 2, PROGRAM)
    out = first.output.file
    here = os.path.dirname(os.path.abspath(args.case))
    sources = [os.path.relpath(f, here) for f in snaps.files]
    series = Series(first.text, first.name, snaps.pattern, snaps.ordering, snaps.ordering_text, len(snaps),
                    mpi_size=comm.size)
    if args.resume:
        problem = _resume(series, out, sources, args.case, comm)
        if problem:
            return fail(comm, problem, 2, PROGRAM)
    say = Reporter(comm, args.quiet)
    done = series.done
    todo = [i for i, s in enumerate(sources) if s not in done]
    skipped = f", {len(snaps.skipped)} other files skipped" if snaps.skipped else ""
    say(f"{first.name}: {len(snaps)} snapshot{'s' if len(snaps) != 1 else ''} of {snaps.pattern} ordered "
        f"{snaps.ordering_text}{skipped}; {comm.size} rank{'s' if comm.size != 1 else ''}; series file {out}"
        + (f"; {len(done)} done already, {len(todo)} to run (--resume)" if args.resume else ""))
    try:
        _run_snapshots(args, comm, snaps, sources, todo, series, out, say, after_snapshot)
    except _Stop as stop:
        return fail(comm, f"{stop}; {len(series.rows)} finished snapshots kept in {out}", stop.status, PROGRAM)
    except KeyboardInterrupt:
        if comm.rank == 0:
            print(f"{PROGRAM}: {args.case}: interrupted; {len(series.rows)} finished snapshots kept in {out}",
                  file=sys.stderr, flush=True)
        return 130
    if comm.rank == 0:
        _write_outputs(first, out, series, say)
    failed = f"; {len(series.failed)} skipped: {', '.join(f['source'] for f in series.failed[:5])}" \
             f"{', ...' if len(series.failed) > 5 else ''} (their reasons are in the file)" if series.failed else ""
    say(f"series written to {out}: {len(series.rows)} of {len(snaps)} snapshots{failed}")
    comm.Barrier()
    return 0


def _resume(series, out: str, sources: list, case_path: str, comm) -> str:
    """Take the finished snapshots of the series file ``out`` into ``series`` (rank 0 reads, every
    rank gets them); the one-line reason to refuse, or ""."""
    from ..output.series import read_series

    problem, old = "", None
    if comm.rank == 0:
        if os.path.exists(out):
            try:
                old = read_series(out)
            except (OSError, ValueError, KeyError) as exc:
                problem = f"--resume: {out}: cannot be read as a series file ({str(exc).splitlines()[0]})"
            else:
                if old.case_text != series.case_text:
                    problem = (f"--resume: {out} was written for another case text ({old.case_name}), not "
                               f"{case_path}'s: resume with the same case, or --output another file")
                else:
                    gone = sorted(old.done - set(sources))
                    if gone:
                        problem = (f"--resume: {out} has {len(gone)} snapshots that particles.path no longer matches "
                                   f"({gone[0]}{', ...' if len(gone) > 1 else ''}): resume with the same files")
    problem, old = comm.bcast((problem, old), root=0)
    if old is not None and not problem:
        index = {s: i for i, s in enumerate(sources)}
        for row in old.rows:
            series.add(dict(row, index=index[row["source"]]))
        for record in old.failed:
            if record["source"] in index:
                series.fail(dict(record, index=index[record["source"]]))
        series.versions = old.versions
        series.coordinates, series.coordinates_source = old.coordinates, old.coordinates_source
    return problem


def _run_snapshots(args, comm, snaps, sources, todo, series, out, say, after_snapshot) -> None:
    """Each snapshot of ``todo`` in turn: its run, its row in ``series``, the file rewritten, its line."""
    from petsc4py import PETSc

    from ..config import CaseError, check_particles, load_case
    from ..output.series import row_of, write_series
    from ..particles import ParticleFileError
    from ..pipeline import NotConvergedError, run_case
    from ..solve.petsc.extremes import SolverOptionError

    petsc_options = split_petsc_options(args.petsc)
    warm, spent = None, []
    for count, i in enumerate(todo):
        source, t0 = sources[i], time.perf_counter()
        try:
            case = load_case(args.case, args.output, snapshot=snaps.files[i])
            check_particles(case)
            _check_dimension(case, series, source)
            _check_memory(case, comm, petsc_options, warm, source)
            results = run_case(case, comm, petsc_options, quiet=not args.verbose or args.quiet,
                               progress_seconds=args.progress, warm=warm, carry=not args.cold)
        except (CaseError, ParticleFileError) as exc:
            warm = None
            _failed(args, comm, series, out, i, snaps.times[i], source, "bad input", str(exc), 2, say)
            continue
        except NotConvergedError as exc:
            warm = None
            _failed(args, comm, series, out, i, snaps.times[i], source, "not converged", str(exc), 1, say)
            continue
        except SolverOptionError as exc:  # the command line's, not the snapshot's: the same for every one
            raise _Stop(f"{args.case}: {exc}", 2) from None
        except PETSc.Error as exc:
            message, status = petsc_error_message(exc)
            raise _Stop(f"{source}: {message}", status) from None
        seconds = time.perf_counter() - t0
        carried = getattr(results, "carried", None)
        warm = None if args.cold else carried
        started_warm = results.warm_started  # a warm start the run declined (particles moved too far) is cold
        series.add(row_of(results, i, snaps.times[i], source, seconds, started_warm))
        series.versions = dict(results.versions)
        if comm.rank == 0:
            write_series(series, out)
        spent.append(seconds)
        left = (len(todo) - count - 1) * float(np.mean(spent))
        say(_line(series.rows, i, len(sources), source, results, seconds, started_warm, left))
        if after_snapshot is not None:
            after_snapshot(i)


def _failed(args, comm, series, out, i, t, source, kind, reason, status, say) -> None:
    """A snapshot that failed: recorded and skipped (``--on-error skip``), else the series stops."""
    from ..output.series import write_series

    reason = " ".join(reason.split())
    if args.on_error == "stop":
        raise _Stop(reason if kind == "bad input" else f"{source}: {reason}", status)
    series.fail({"index": i, "time": float(t), "source": source, "kind": kind, "reason": reason})
    if comm.rank == 0:
        write_series(series, out)
        print(f"{PROGRAM}: skipped [{i + 1}/{series.n_snapshots}] {source}: {kind}: {reason}",
              file=sys.stderr, flush=True)


def _check_memory(case, comm, petsc_options: dict, warm, source: str) -> None:
    """A snapshot that cannot run here (the single run's refusal, ``solve/petsc/limits.py``, with the
    previous snapshot's carried vectors held beside this one's run) is bad input."""
    from ..config import CaseError
    from ..solve.petsc.limits import plan_of, refusal

    if getattr(case.particles, "is_matrix", False):
        return
    problem = refusal(plan_of(case, comm.size, petsc_options)[0], comm, warm.nbytes if warm is not None else 0.0)
    if problem:
        raise CaseError(f"{source}: {problem}")


def _coordinates(case) -> str:
    """The coordinates of a snapshot's file that vary (``x, y``): the dimension of its set."""
    particles = getattr(case.particles, "fluid", case.particles)
    axes = getattr(particles, "chosen_axes", None)
    return "" if axes is None else ", ".join("xyz"[a] for a in axes.varying)


def _check_dimension(case, series, source: str) -> None:
    """A snapshot whose file varies in other coordinates than the series' first (a 3-D file in a
    2-D series, which a single run would project with a warning) is bad input."""
    from ..config import CaseError

    mine = _coordinates(case)
    if not series.coordinates:
        series.coordinates, series.coordinates_source = mine, source
        return
    if mine != series.coordinates:
        first = series.coordinates_source
        raise CaseError(f"{case.path}: particles.dim: {source}: a {len(mine.split(', '))}-D snapshot ({mine} vary) in "
                        f"a series of {len(series.coordinates.split(', '))}-D ones ({series.coordinates} vary in "
                        f"{first}): snapshots of one dimension, please")


def _line(rows, i: int, total: int, source: str, r, seconds: float, warm: bool, left: float) -> str:
    """The line of one finished snapshot."""
    row = next(x for x in rows if x["index"] == i)
    t = "" if not np.isfinite(row["time"]) else f"  t = {row['time']:.6g}"
    kappa = f"κ = {r.condition_number:.10g} (rel. err. {r.condition_number_error_estimate:.1e})"
    if not r.symmetric:
        kappa += f", κ₂ = {r.condition_number_2:.10g}"
    eigen = row["eigen_seconds"]
    return (f"[{i + 1}/{total}] {source}{t}  N = {r.n_particles}  {kappa}  λ_min = {row['lambda_min']:.10g}  "
            f"λ_max = {row['lambda_max']:.10g}  {seconds:.2f} s"
            + (f" (eigen {eigen:.2f} s{', warm' if warm else ''})" if np.isfinite(eigen) else "")
            + f"  about {_seconds(left)} left")


def _seconds(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.1f} h"


def _write_outputs(case, out: str, series, say) -> None:
    """The plots and the report of the series file, as the case's output asks."""
    from ..output.series import write_series, write_series_plots, write_series_report

    if not os.path.exists(out):  # nothing finished and nothing failed: an empty series file all the same
        write_series(series, out)
    figures = write_series_plots(out) if case.output.plots else []
    for path in figures:
        say(f"plot written to {path}")
    if case.output.report:
        say(f"report written to {write_series_report(out, figures)}")
