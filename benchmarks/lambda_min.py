"""λ_min methods side by side: every (size, method) of a round in a fresh ``mpiexec`` process, the
rounds alternating the methods (baseline, new, baseline, new, ...) so that the load of a shared
machine falls on all of them alike; medians over the rounds and ratios against the first method.

    ./run.sh python benchmarks/lambda_min.py --dim 2 --n 300,1000 --jitter 0.2 --tol 1e-6 --rounds 2
    ./run.sh python benchmarks/lambda_min.py --dim 2 --n 300 --tol 1e-8 --methods davidson-hypre,gd-hypre,krylovschur
    ./run.sh python benchmarks/lambda_min.py --dim 3 --n 60 --jitter 0.2 --tol 1e-6
    ./run.sh python benchmarks/lambda_min.py --dim 2 --n 300 --variant hmis gd-hypre \\
        "-lambda_min_st_pc_hypre_boomeramg_coarsen_type HMIS -lambda_min_st_pc_hypre_boomeramg_interp_type ext+i"
    ./run.sh python benchmarks/lambda_min.py --dim 2 --n 1000 --methods gd-hypre \\
        --variant minus-L gd-hypre "solve.lambda_min_pc_moment=1"

A variant's OPTIONS are PETSc options and ``solve.KEY=VALUE`` case settings (numbers).

Each child runs the whole pipeline (``run_case``, the case of ``_util.make_case`` with
``solve.lambda_min_method`` set) with PETSc's log on, and reports: the λ_min stage's seconds
(slowest rank) and the whole run's; SLEPc attempts (the first solve and the repeats that
tightened its residual until the error estimate met ``tol``) and the last attempt's iterations;
PCSetUp and PCApply calls on rank 0 (only the λ_min solve uses a preconditioner: one PCSetUp
per level hierarchy means the set-up was reused by every attempt); MatMult calls (λ_min and
λ_max, a multigrid's own products included); λ_min, its relative error estimate and its
relative difference to the first method's; the peak resident memory of the largest rank
(``ru_maxrss``: a per-process high-water mark, hence the fresh processes), the rank's share of
the matrix (12 bytes a non-zero) and the issue's target 3 × share + 300 MB.  The driver prints
the table and writes benchmarks/out/lambda-min-d{dim}-n{n}-j{jitter}-tol{tol}[-TAG].{json,csv}.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import tempfile
import time

from sph_slepc.runtime import set_environment_defaults

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from scaling import BYTES_PER_NONZERO, TARGET_EXTRA_MB, TARGET_FACTOR, peak_rss_mb, run_child  # noqa: E402

EVENTS = ("PCSetUp", "PCApply", "MatMult")


def run_one(args) -> None:
    set_environment_defaults()  # before NumPy is first imported, as ``python -m sph_slepc`` does
    import dataclasses

    from mpi4py import MPI
    from petsc4py import PETSc

    PETSc.Log.begin()
    import _util
    from sph_slepc.arguments import split_petsc_options
    from sph_slepc.pipeline import run_case

    comm = MPI.COMM_WORLD
    case = _util.make_case(args.dim, args.n, args.jitter, args.tol, name=f"lambda-min-d{args.dim}-n{args.n}")
    tokens = shlex.split(args.options)
    settings = dict(t[len("solve."):].split("=", 1) for t in tokens if t.startswith("solve."))
    types = {f.name: f.type for f in dataclasses.fields(case.solve)}
    settings = {k: (float if types[k] in (float, "float") else int)(v) for k, v in settings.items()}
    case = dataclasses.replace(case, solve=dataclasses.replace(case.solve, lambda_min_method=args.method, **settings))
    options = split_petsc_options([t for t in tokens if not t.startswith("solve.")])
    comm.Barrier()
    t0 = time.perf_counter()
    res = run_case(case, comm, petsc_options=options, quiet=True)
    total = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    counts = {e: _util.event_count(e) for e in EVENTS}
    peaks = comm.gather(peak_rss_mb(), root=0)
    if comm.rank:
        return
    s = res.solves["lambda_min"]
    share_mb = BYTES_PER_NONZERO * res.nnz / comm.size / 2**20
    row = {
        "dim": args.dim, "n": args.n, "N": res.n_particles, "jitter": args.jitter, "tol": args.tol,
        "ranks": comm.size, "label": args.label, "method": args.method, "options": args.options,
        "slepc_method": s["method"], "lambda_min_s": res.timings["lambda_min"], "total_s": total,
        "timings": res.timings, "attempts": s["attempts"], "iterations": s["iterations"],
        **{f"{e}_count": counts[e] for e in EVENTS},
        "lambda_min": res.lambda_min, "relative_error_estimate": s["relative_error_estimate"],
        "lambda_max": res.lambda_max, "condition_number": res.condition_number,
        "peak_mb": max(peaks), "peak_mb_per_rank": peaks, "share_mb": share_mb,
        "target_mb": TARGET_FACTOR * share_mb + TARGET_EXTRA_MB, "nnz": res.nnz,
    }
    row["fits_target"] = row["peak_mb"] <= row["target_mb"]
    row["machine"] = _util.machine()
    with open(args.json_out, "w") as fh:
        json.dump(row, fh, indent=1, default=float)


def variants(args) -> list[tuple[str, str, str]]:
    out = [(m, m, "") for m in args.methods.split(",") if m]
    out += [tuple(v) for v in (args.variant or [])]
    return out


def drive(args) -> None:
    import _util

    rows = []
    ns = [int(v) for v in args.n.split(",")]
    for round_ in range(args.rounds):
        for n in ns:
            for label, method, options in variants(args):
                with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tmp:
                    path = tmp.name
                cmd = [*args.mpiexec.split(), "-n", str(args.ranks), sys.executable, os.path.abspath(__file__),
                       "--one", "--dim", str(args.dim), "--n", str(n), "--jitter", repr(args.jitter),
                       "--tol", repr(args.tol), "--label", label, "--method", method, "--options", options,
                       "--json-out", path]
                t0 = time.perf_counter()
                failed = run_child(cmd, path, args.timeout)
                if failed:
                    print(f"  round {round_ + 1}, n = {n}, {label}: failed ({failed}) after "
                          f"{time.perf_counter() - t0:.0f} s", flush=True)
                    rows.append({"dim": args.dim, "n": n, "label": label, "round": round_, "failed": failed})
                else:
                    with open(path) as fh:
                        row = json.load(fh)
                    row["round"] = round_
                    rows.append(row)
                    print(f"  round {round_ + 1}, n = {n}, {label}: λ_min {row['lambda_min_s']:.2f} s, whole run "
                          f"{row['total_s']:.2f} s, {row['attempts']} attempts, PCSetUp {row['PCSetUp_count']}, "
                          f"PCApply {row['PCApply_count']}, λ_min {row['lambda_min']:.12g}, peak {row['peak_mb']:.0f} MB",
                          flush=True)
                os.unlink(path)
    table = summarise(rows, args)
    print_table(table, rows, args)
    tag = (f"lambda-min-d{args.dim}-n{args.n.replace(',', '_')}-j{args.jitter:g}-tol{args.tol:g}"
           + (f"-{args.tag}" if args.tag else ""))
    ok = [r for r in rows if "failed" not in r]
    _util.write_json(_util.out_path(tag + ".json"), {"args": vars(args), "rows": rows, "table": table,
                                                     "machine": ok[0]["machine"] if ok else {}})
    _util.write_csv(_util.out_path(tag + ".csv"), table)
    print(f"written benchmarks/out/{tag}.json, {tag}.csv")


def summarise(rows, args) -> list[dict]:
    """One line per (n, method): medians over the rounds, ratios against the first method."""
    import _util

    labels = [v[0] for v in variants(args)]
    table = []
    for n in sorted({r["n"] for r in rows}):
        base = None
        for label in labels:
            runs = [r for r in rows if r["n"] == n and r["label"] == label and "failed" not in r]
            failed = sum(1 for r in rows if r["n"] == n and r["label"] == label and "failed" in r)
            if not runs:
                table.append({"n": n, "label": label, "failed": failed})
                continue
            line = {"dim": args.dim, "n": n, "N": runs[0]["N"], "label": label, "method": runs[0]["slepc_method"],
                    "runs": len(runs), "failed": failed,
                    "lambda_min_s": _util.median([r["lambda_min_s"] for r in runs]),
                    "total_s": _util.median([r["total_s"] for r in runs]),
                    "attempts": runs[-1]["attempts"], "iterations": runs[-1]["iterations"],
                    **{f"{e}_count": runs[-1][f"{e}_count"] for e in EVENTS},
                    "lambda_min": runs[-1]["lambda_min"], "relative_error_estimate": runs[-1]["relative_error_estimate"],
                    "peak_mb": max(r["peak_mb"] for r in runs), "share_mb": runs[0]["share_mb"],
                    "target_mb": runs[0]["target_mb"]}
            line["fits_target"] = line["peak_mb"] <= line["target_mb"]
            base = base or line
            line["ratio_lambda_min_s"] = line["lambda_min_s"] / base["lambda_min_s"]
            line["ratio_total_s"] = line["total_s"] / base["total_s"]
            line["difference_to_first"] = line["lambda_min"] / base["lambda_min"] - 1.0
            table.append(line)
    return table


def print_table(table, rows, args) -> None:
    ok = [r for r in rows if "failed" not in r]
    m = ok[0]["machine"] if ok else {}
    print(f"\nλ_min methods: d = {args.dim}, jitter {args.jitter:g}, tol {args.tol:g}, {args.ranks} ranks, medians of "
          f"{args.rounds} alternating rounds; {m.get('date_utc')}, {m.get('cpus')} cores, {m.get('memory_gb')} GB")
    print(f"{'n':>5}{'N':>9} {'method':<16}{'λ_min s':>8}{'ratio':>6}{'run s':>7}{'ratio':>6}{'att':>4}{'it':>4}"
          f"{'PCSetUp':>8}{'PCApply':>8}{'MatMult':>8}{'λ_min':>20}{'est':>8}{'vs 1st':>9}{'peak MB':>8}{'share':>6}"
          f"{'fits':>5}")
    for t in table:
        if "lambda_min_s" not in t:
            print(f"{t['n']:5d}{'':9} {t['label']:<16} failed in all {t['failed']} runs")
            continue
        print(f"{t['n']:5d}{t['N']:9d} {t['label']:<16}{t['lambda_min_s']:8.2f}{t['ratio_lambda_min_s']:6.2f}"
              f"{t['total_s']:7.1f}{t['ratio_total_s']:6.2f}{t['attempts']:4d}{t['iterations']:4d}"
              f"{t['PCSetUp_count']:8d}{t['PCApply_count']:8d}{t['MatMult_count']:8d}{t['lambda_min']:20.13g}"
              f"{t['relative_error_estimate']:8.1e}{t['difference_to_first']:+9.1e}{t['peak_mb']:8.0f}"
              f"{t['share_mb']:6.0f}{'yes' if t['fits_target'] else 'no':>5}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--dim", type=int, default=2, choices=(1, 2, 3))
    ap.add_argument("--n", default="300", help="comma-separated cells per direction")
    ap.add_argument("--jitter", type=float, default=0.2)
    ap.add_argument("--tol", type=float, default=1e-6, help="solve.tol (the relative error wanted)")
    ap.add_argument("--methods", default="krylovschur,davidson-hypre,gd-hypre",
                    help="solve.lambda_min_method values, comma-separated; the first is the baseline of the ratios")
    ap.add_argument("--variant", nargs=3, action="append", metavar=("LABEL", "METHOD", "OPTIONS"),
                    help="a method with PETSc options (one quoted string), after --methods")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds (medians over them)")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per child")
    ap.add_argument("--tag", default="")
    ap.add_argument("--one", action="store_true", help="one (size, method) in this process (under mpiexec)")
    ap.add_argument("--label", default="")
    ap.add_argument("--method", default="gd-hypre")
    ap.add_argument("--options", default="")
    ap.add_argument("--json-out", default=os.devnull)
    args = ap.parse_args()
    if args.one:
        args.n = int(args.n)
        run_one(args)
    else:
        drive(args)


if __name__ == "__main__":
    main()
