"""Warm starts for a series of snapshots: cold against warm, per snapshot, in the same process.

    ./run.sh python benchmarks/warm_starts.py --n 150 --tol 1e-8,1e-6 --snapshots 4 --dt 0.001 --repeats 3
    mpiexec -n 2 python benchmarks/warm_starts.py --n 250 --tol 1e-8 --series taylor-green
    ./run.sh python benchmarks/warm_starts.py --series none --cases cases/series/taylor-green-sisph-2d-n101.yaml \
        --snapshots 6 --start-residuals

Two smoothly moving 2-D series, each snapshot written as a PySPH HDF5 file (its particles in a
shuffled order, as a run's output need not keep them in any) and read back through
``kind: file``: ``taylor-green`` (``TaylorGreenParticles`` at t = 0.5 + k Δt L/U, with ``gid``:
mapped by identity; a lattice carried by the flow, whose symmetry leaves a plateau of degenerate
values at the top), ``disordered`` (a lattice jittered by 0.25 δr advected by the same flow
for k Δt, without ``gid``: mapped by position, each particle to its nearest previous one) and
``disordered-identity`` (the same with ``gid``, as an SPH code writes it: mapped by identity).
``--cases`` adds series cases (``cases/series/*.yaml``: a real run's snapshots, in the series
command's order, the first ``--snapshots`` of them), each snapshot run as that case with
``solve.tol`` set to each ``--tol``.
Per snapshot and tolerance: the cold run (``run_case(case, comm)``) and the warm run
(``warm=`` the previous snapshot's warm run's ``results.carried``, ``carry=True``), alternating,
``--repeats`` times each; the eigen-solve seconds (``results.timings['extremes']``, the slowest
rank; the warm run's mapping stage ``warm_start`` and its gathering ``carry`` beside it) as
medians, their ratio warm/cold, each solve's seconds cold/warm (``min s``, ``max s``: λ_min, λ_max),
the λ_min Davidson or Krylov–Schur iterations and products, how many
earlier snapshots the warm run started from (``from``: 1 the previous one, 2 the previous two, an
extrapolation in time, ``solve/warm.py``), the age
of the warm λ_min's multigrid hierarchy (snapshots since it was built, ``solve/petsc/reuse.py``;
0: built for this one, −1: none carried),
λ_max's restarts, both λ's and their relative error estimates, and the largest difference
between the cold and warm λ's relative to the sum of their estimates (≤ 1: the same value).
With ``--start-residuals``, how near the start is (one more cold and warm run per snapshot, stopped
at the extremes' entry, untimed): the relative residuals ‖Ay − θy‖/θ on this snapshot's matrix of
the Rayleigh–Ritz pairs of the λ_min start (the lowest pair and the largest over the lowest
four; the cold run's box modes beside the warm run's mapped vectors) and of the λ_max start vector,
against the residual the λ_min solve ended with.
Prints the table, writes ``benchmarks/out/warm-starts-TAG.{csv,json}`` and the log
``docs/runs/warm-starts-TAG.log``.
"""
from __future__ import annotations

import argparse
import datetime
import io
import os
import statistics
import sys
import tempfile

from sph_slepc.runtime import set_environment_defaults

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

T0 = 0.5


def write_series(folder: str, kind: str, n: int, snapshots: int, dt: float) -> list:
    """The snapshots' files (rank 0 writes them): [path, ...]."""
    import numpy as np
    from particle_files import pysph_properties, write_pysph_hdf5

    from sph_slepc.particles import Lattice, TaylorGreenParticles, rk4, wrap_into_box

    paths = []
    start = Lattice(2, n, jitter=0.25, seed=7).positions(np.arange(n * n)) / n
    for k in range(snapshots):
        if kind == "taylor-green":
            tg = TaylorGreenParticles(n, time=T0 + k * dt)
            x, fields = tg.positions(np.arange(n * n)), {"gid": tg.identity}
        else:
            steps = max(1, int(round(1000 * k * dt)))
            x = wrap_into_box(rk4(start, k * dt, steps) * n if k else start * n, np.full(2, float(n)))
            fields = {"gid": np.arange(n * n)} if kind == "disordered-identity" else {}
        order = np.random.default_rng(k).permutation(len(x))
        path = os.path.join(folder, f"{kind}-{n}-{k}.hdf5")
        write_pysph_hdf5(path, {"fluid": pysph_properties(x[order], {f: v[order] for f, v in fields.items()})})
        paths.append(path)
    return paths


def case_of(path: str, n: int, tol: float, folder: str):
    import yaml

    from sph_slepc.config import load_case

    case_path = path + f"-{tol:g}.yaml"
    with open(case_path, "w") as fh:
        yaml.safe_dump({"particles": {"kind": "file", "path": path, "dim": 2, "spacing": 1.0, "box": [float(n)] * 2},
                        "solve": {"tol": tol}, "output": {"file": os.path.join(folder, "r.h5"), "plots": False}}, fh)
    return load_case(case_path)


def series_case_of(case_path: str, tol: float, folder: str, rank: int):
    """(name, a copy of the series case ``case_path`` with ``solve.tol`` = ``tol``, its particle
    path made absolute and its output in ``folder``; written by rank 0)."""
    import yaml

    with open(case_path) as fh:
        raw = yaml.safe_load(fh)
    name = raw.get("name", os.path.splitext(os.path.basename(case_path))[0])
    given = raw["particles"]["path"]
    raw["particles"]["path"] = given if os.path.isabs(given) else os.path.join(
        os.path.dirname(os.path.abspath(case_path)), given)
    raw.setdefault("solve", {})["tol"] = tol
    raw["output"] = {"file": os.path.join(folder, "r.h5"), "plots": False}
    copy = os.path.join(folder, f"{name}-{tol:g}.yaml")
    if rank == 0:
        with open(copy, "w") as fh:
            yaml.safe_dump(raw, fh)
    return name, copy


class _Probed(Exception):
    """Raised at the extremes' entry once the start has been measured (the run stops there)."""


def start_residuals(case, comm, warm) -> dict:
    """The relative residuals ‖Ay − θy‖/θ of the Rayleigh–Ritz pairs of the λ_min start (null
    space projected out) and of the λ_max start vector on this snapshot's matrix: a run (cold if
    ``warm`` is None) stopped at the extremes' entry."""
    import numpy as np

    from sph_slepc import pipeline
    from sph_slepc.solve.petsc.extremes import ritz_pairs

    found = {}
    original = pipeline.solve_extremes

    def probe(mat, null_space, tol, methods, ncv, **kw):
        initial = kw.get("initial") or {}
        units = []
        for z in null_space:
            u = z.copy()
            u.scale(1.0 / u.norm())
            units.append(u)
        for name in ("lambda_min", "lambda_max"):
            vectors = []
            for v in initial.get(name, []):
                y = v.copy()
                for u in units:
                    y.axpy(-u.dot(y), u)
                vectors.append(y)
            if not vectors:
                continue
            theta, ritz, residuals = ritz_pairs(mat, vectors, "smallest" if name == "lambda_min" else "largest")
            found[name] = (residuals / np.abs(theta)).tolist()
            for y in ritz:
                y.destroy()
        for u in units:
            u.destroy()
        raise _Probed

    pipeline.solve_extremes = probe
    try:
        pipeline.run_case(case, comm, quiet=True, warm=warm, carry=False)
    except _Probed:
        pass
    finally:
        pipeline.solve_extremes = original
    return found


def measure(args) -> list:
    from mpi4py import MPI

    from sph_slepc.config import load_case, series_snapshots
    from sph_slepc.pipeline import run_case

    comm = MPI.COMM_WORLD
    rows = []
    folder = comm.bcast(tempfile.mkdtemp(prefix="warm-starts-") if comm.rank == 0 else None, root=0)
    jobs = []  # (series, N or None, tol, [case of each snapshot, made when needed])
    for kind in args.series:
        for n in args.n:
            paths = write_series(folder, kind, n, args.snapshots, args.dt) if comm.rank == 0 else None
            paths = comm.bcast(paths, root=0)
            for tol in args.tol:
                jobs.append((kind, tol, [(lambda p=p, n=n, tol=tol: case_of(p, n, tol, folder)) for p in paths]))
    for case_path in args.cases:
        for tol in args.tol:
            name, copy = series_case_of(case_path, tol, folder, comm.rank)
            comm.Barrier()
            files = series_snapshots(copy).files[:args.snapshots]
            jobs.append((name, tol, [(lambda f=f, copy=copy: load_case(copy, snapshot=f)) for f in files]))
    for kind, tol, makers in jobs:
        previous = None
        for k, make in enumerate(makers):
            case = make() if comm.rank == 0 else None
            comm.Barrier()
            case = make() if comm.rank != 0 else case
            cold, warm = [], []
            for _ in range(args.repeats):
                cold.append(run_case(case, comm, quiet=True))
                warm.append(run_case(case, comm, quiet=True, warm=previous, carry=True))
            row = row_of(kind, case.particles.n_particles, tol, k, cold, warm, previous is not None)
            if args.start_residuals:
                row["start_cold"] = start_residuals(case, comm, None)
                if previous is not None:
                    row["start_warm"] = start_residuals(case, comm, previous)
            rows.append(row)
            previous = warm[-1].carried
            say(comm, line_of(rows[-1]))
            if args.start_residuals:
                say(comm, start_line_of(rows[-1]))
    return rows


def row_of(kind, N, tol, k, cold, warm, started) -> dict:
    def med(runs, key):
        return statistics.median(r.timings.get(key, 0.0) for r in runs)

    c, w = cold[-1].solves, warm[-1].solves
    agree = max(abs(c[s]["value"] - w[s]["value"]) / (c[s]["error_estimate"] + w[s]["error_estimate"])
                for s in ("lambda_min", "lambda_max"))
    return {
        "series": kind, "N": N, "tol": tol, "snapshot": k, "warm": started,
        "warm_from": int(warm[-1].warm_started),  # earlier snapshots the warm run started from (2: extrapolated)
        "cold_s": med(cold, "extremes"), "warm_s": med(warm, "extremes"),
        "ratio": med(warm, "extremes") / med(cold, "extremes"),
        "warm_start_s": med(warm, "warm_start"), "carry_s": med(warm, "carry"),
        "cold_min_s": med(cold, "lambda_min"), "warm_min_s": med(warm, "lambda_min"),
        "cold_max_s": med(cold, "lambda_max"), "warm_max_s": med(warm, "lambda_max"),
        "min_method": c["lambda_min"]["method"], "max_method": c["lambda_max"]["method"],
        "cold_min_it": c["lambda_min"]["iterations"], "warm_min_it": w["lambda_min"]["iterations"],
        "cold_min_products": c["lambda_min"]["matvecs"], "warm_min_products": w["lambda_min"]["matvecs"],
        "cold_min_attempts": c["lambda_min"]["attempts"], "warm_min_attempts": w["lambda_min"]["attempts"],
        "warm_pc_age": w["lambda_min"].get("pc_age", -1),
        "min_residual_tol_warm": w["lambda_min"].get("residual_tol", float("nan")),
        "cold_max_it": c["lambda_max"]["iterations"], "warm_max_it": w["lambda_max"]["iterations"],
        "lambda_min_cold": c["lambda_min"]["value"], "lambda_min_warm": w["lambda_min"]["value"],
        "lambda_max_cold": c["lambda_max"]["value"], "lambda_max_warm": w["lambda_max"]["value"],
        "est_min_cold": c["lambda_min"]["relative_error_estimate"], "est_min_warm": w["lambda_min"]["relative_error_estimate"],
        "est_max_cold": c["lambda_max"]["relative_error_estimate"], "est_max_warm": w["lambda_max"]["relative_error_estimate"],
        "difference_over_estimates": agree,
    }


HEADER = (f"{'series':>12} {'N':>6} {'tol':>5} {'k':>2} {'cold s':>7} {'warm s':>7} {'ratio':>5} {'map s':>5} "
          f"{'min s c/w':>11} {'max s c/w':>11} "
          f"{'min it c/w':>10} {'from':>4} {'age':>3} {'max it c/w':>10} {'lambda_min (warm)':>18} {'est':>7} {'lambda_max (warm)':>17} "
          f"{'est':>7} {'|c-w|/est':>9}")


def line_of(r: dict) -> str:
    return (f"{r['series']:>12} {r['N']:>6} {r['tol']:>5.0e} {r['snapshot']:>2} {r['cold_s']:>7.3f} {r['warm_s']:>7.3f} "
            f"{r['ratio']:>5.2f} {r['warm_start_s'] + r['carry_s']:>5.3f} "
            f"{r['cold_min_s']:>5.3f}/{r['warm_min_s']:<5.3f} {r['cold_max_s']:>5.3f}/{r['warm_max_s']:<5.3f} "
            f"{str(r['cold_min_it']) + '/' + str(r['warm_min_it']):>10} {r['warm_from']:>4} {r['warm_pc_age']:>3} "
            f"{str(r['cold_max_it']) + '/' + str(r['warm_max_it']):>10} {r['lambda_min_warm']:>18.12g} "
            f"{r['est_min_warm']:>7.1e} {r['lambda_max_warm']:>17.12g} {r['est_max_warm']:>7.1e} "
            f"{r['difference_over_estimates']:>9.2f}")


def start_line_of(r: dict) -> str:
    """The start's relative residuals: λ_min's lowest Ritz pair / the largest of the lowest four,
    cold (box modes) then warm (mapped), λ_max's start vector, and the residual λ_min ended at."""
    def pairs(found):
        values = found.get("lambda_min") if found else None
        return "-" if not values else f"{values[0]:.2g}/{max(values[:4]):.2g}"

    def top(found):
        values = found.get("lambda_max") if found else None
        return "-" if not values else f"{values[0]:.2g}"

    cold, warm = r.get("start_cold"), r.get("start_warm")
    return (f"{'':>12} start r/θ: λ_min cold {pairs(cold)}, warm {pairs(warm)}; λ_max cold {top(cold)}, "
            f"warm {top(warm)}; λ_min ended at {r['min_residual_tol_warm']:.2g}")


LOG = io.StringIO()


def say(comm, line: str) -> None:
    if comm.rank == 0:
        print(line, flush=True)
        LOG.write(line + "\n")


def main() -> None:
    set_environment_defaults()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="150", help="lattice sides, comma-separated (N = n²)")
    parser.add_argument("--tol", default="1e-8,1e-6")
    parser.add_argument("--series", default="taylor-green,disordered,disordered-identity", help="'none' for only --cases")
    parser.add_argument("--cases", default="", help="series case files, comma-separated (a real run's snapshots)")
    parser.add_argument("--start-residuals", action="store_true",
                        help="also the starts' Rayleigh–Ritz residuals on each snapshot's matrix (untimed runs)")
    parser.add_argument("--snapshots", type=int, default=4)
    parser.add_argument("--dt", type=float, default=0.001, help="time between snapshots, in L/U")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tag", default="")
    args = parser.parse_args()
    args.n = [int(v) for v in args.n.split(",")]
    args.tol = [float(v) for v in args.tol.split(",")]
    args.series = [] if args.series in ("", "none") else args.series.split(",")
    args.cases = [c for c in args.cases.split(",") if c]

    from mpi4py import MPI

    from _util import write_csv, write_json

    comm = MPI.COMM_WORLD
    say(comm, f"warm starts: {' '.join(sys.argv[1:]) or '(defaults)'}; {comm.size} rank(s); "
              f"{datetime.date.today().isoformat()}")
    say(comm, f"Δt = {args.dt:g} L/U between snapshots (t0 = {T0:g}), medians of {args.repeats} alternating "
              "cold/warm runs; seconds: results.timings['extremes'] (map s: warm_start + carry stages)")
    say(comm, HEADER)
    rows = measure(args)
    warm_rows = [r for r in rows if r["warm"]]
    if warm_rows:
        say(comm, f"warm/cold over the warm snapshots: median {statistics.median(r['ratio'] for r in warm_rows):.2f}, "
                  f"largest {max(r['ratio'] for r in warm_rows):.2f}; largest |cold − warm|/(sum of estimates) "
                  f"{max(r['difference_over_estimates'] for r in rows):.2f}")
    if comm.rank == 0:
        tag = args.tag or f"n{'-'.join(map(str, args.n))}-{comm.size}ranks"
        from _util import out_path

        write_csv(out_path(f"warm-starts-{tag}.csv"), rows)
        write_json(out_path(f"warm-starts-{tag}.json"), {"args": vars(args), "rows": rows})
        log = os.path.join(os.path.dirname(HERE), "docs", "runs", f"warm-starts-{tag}.log")
        with open(log + ".tmp", "w") as fh:
            fh.write(LOG.getvalue())
        os.replace(log + ".tmp", log)


if __name__ == "__main__":
    main()
