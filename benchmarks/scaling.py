"""Scaling of the whole pipeline with N, in 2-D and 3-D, on 1 and 2 ranks: seconds per stage, peak
resident memory per rank against the rank's share of the matrix, and κ (with its error against
Eq. (20) on perfect lattices).

    ./run.sh python benchmarks/scaling.py --dim 2 --n 100,200,400 --jitter 0.2          # ranks 1 and 2
    ./run.sh python benchmarks/scaling.py --dim 3 --n 22,30,40 --jitter 0.2
    ./run.sh python benchmarks/scaling.py --dim 2 --n 100,316,1000 --jitter 0.2 --tol 1e-6   # N = 1e4 .. 1e6
    ./run.sh python benchmarks/scaling.py --dim 3 --n 22,46,100 --jitter 0.2 --tol 1e-6     # N = 1e4 .. 1e6
    ./run.sh python benchmarks/scaling.py --plot benchmarks/out/scaling-d2-j0.2.json benchmarks/out/scaling-d3-j0.2.json
    ./run.sh python benchmarks/scaling.py --plot benchmarks/out/scaling-d2-j0.2.json --stages extremes
    mpiexec -n 2 .venv/bin/python benchmarks/scaling.py --one --dim 3 --n 100 --jitter 0.2 --tol 1e-6 \
        --json-out benchmarks/out/one.json                                        # one size by hand

The driver (the first forms) runs every (ranks, n) in a FRESH process, ``mpiexec -n R python
benchmarks/scaling.py --one ...``, because the peak resident memory that Linux reports
(``getrusage(RUSAGE_SELF).ru_maxrss``) is a high-water mark of the whole process: a second size
in the same process would report the larger of the two.  Each child writes one JSON; the driver
prints the table and writes benchmarks/out/scaling-d{dim}-j{jitter}[-TAG].{json,csv,png}.  ``--one``
can also be run by hand under any ``mpiexec -n R``.  ``--plot FILE...`` draws time and peak
memory against N (log-log) from the JSONs of several driver runs, with the exponents p of
least-squares fits t ∝ N^p in the legend (``--stages`` adds stages; memory also as peak − base).

Per row: median seconds per stage over ``--repeats`` (``Results.timings``, slowest rank) and of
the whole ``run_case``; the 2-rank speed-up against the 1-rank row of the same N (the baseline);
the peak resident memory of the largest rank and of an idle process that has imported everything
(``base``); the matrix share per rank, 12 bytes a non-zero (8 value + 4 column index) ×
``Results.nnz`` / R, and peak/share; ``fits``: the issue's target, peak ≤ 3 × share + 300 MB.
The pipeline runs with its defaults but ``solve.tol`` (the error wanted).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

from sph_slepc.runtime import set_environment_defaults

HERE = os.path.dirname(os.path.abspath(__file__))
BYTES_PER_NONZERO = 12
TARGET_FACTOR, TARGET_EXTRA_MB = 3.0, 300.0
DEFAULT_N = {2: "100,316,1000", 3: "22,46,100"}  # N ≈ 1e4, 1e5, 1e6


def peak_rss_mb() -> float:
    """This process's peak resident memory so far (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- one size, in this process -------------------------------------------------------------------

def run_one(args) -> None:
    set_environment_defaults()  # before NumPy is first imported, as ``python -m sph_slepc`` does
    import numpy as np
    from mpi4py import MPI

    import _util
    from sph_slepc.pipeline import run_case

    from petsc4py import PETSc

    comm = MPI.COMM_WORLD
    PETSc.Log.begin()  # per-stage messages and reductions (the pipeline's stages are PETSc log stages)
    base_mb = comm.allreduce(peak_rss_mb(), op=MPI.MAX)
    case = _util.make_case(args.dim, args.n, args.jitter, args.tol, args.kernel, args.h_over_dr,
                           name=f"scaling-d{args.dim}-n{args.n}")
    stages, totals, res = {}, [], None
    for _ in range(args.repeats):
        comm.Barrier()
        t0 = time.perf_counter()
        res = run_case(case, comm, quiet=True)
        totals.append(comm.allreduce(time.perf_counter() - t0, op=MPI.MAX))
        for key, value in res.timings.items():
            stages.setdefault(key, []).append(value)
    peaks = comm.gather(peak_rss_mb(), root=0)
    log = petsc_stage_summary(comm)
    if comm.rank:
        return
    share_mb = BYTES_PER_NONZERO * res.nnz / comm.size / 2**20
    row = {
        "dim": args.dim, "n": args.n, "N": res.n_particles, "jitter": args.jitter, "tol": args.tol,
        "ranks": comm.size, "kernel": res.kernel, "h_over_dr": res.h_over_dr, "repeats": args.repeats,
        "nnz": res.nnz, "nnz_per_row": res.nnz / res.n_particles,
        "stages_s": {k: float(np.median(v)) for k, v in stages.items()},
        "stages_all_s": stages, "total_s": float(np.median(totals)), "totals_s": totals,
        "peak_mb_per_rank": peaks, "peak_mb": max(peaks), "base_mb": base_mb,
        "share_mb": share_mb, "peak_over_share": max(peaks) / share_mb,
        "target_mb": TARGET_FACTOR * share_mb + TARGET_EXTRA_MB,
        "fits_target": max(peaks) <= TARGET_FACTOR * share_mb + TARGET_EXTRA_MB,
        "lambda_min": res.lambda_min, "lambda_max": res.lambda_max, "condition_number": res.condition_number,
        "methods": {k: v.get("method") for k, v in res.solves.items()},
        "iterations": {k: v.get("iterations") for k, v in res.solves.items()},
        "n_components": res.n_components,
        "matvecs": {k: v.get("matvecs") for k, v in res.solves.items()},
        "pc_applications": {k: v.get("pc_applications") for k, v in res.solves.items()},
        # the halo: ghost entries each rank receives a product (the off-diagonal block's columns)
        "ghosts_per_rank": res.ghosts, "halo_bytes_total": 8 * sum(res.ghosts),
        "halo_bytes_max": 8 * max(res.ghosts, default=0),
        "log_stages": {k: {q: v / args.repeats if q != "seconds" else v for q, v in d.items()}
                       for k, d in log.items()},
        "reductions": stage_reductions(log, res.solves, args.repeats),
    }
    if res.theory:
        exact = res.theory["condition_number_exact"]
        row["condition_number_exact"] = exact
        row["kappa_error"] = res.condition_number / exact - 1
    row["machine"] = _util.machine()
    with open(args.json_out, "w") as fh:
        json.dump(row, fh, indent=1, default=float)


def petsc_stage_summary(comm) -> dict:
    """PETSc's own per-stage figures from its log ('Summary of Stages' of ``PETSc.Log.view``):
    {stage: {seconds (mean over ranks), messages (all ranks), message_bytes (mean length),
    reductions}}, summed over the repeats; on rank 0 ({} elsewhere)."""
    from petsc4py import PETSc

    with tempfile.NamedTemporaryFile(suffix=".log", delete=False) as tmp:
        path = tmp.name
    viewer = PETSc.Viewer().createASCII(path, comm=comm)
    PETSc.Log.view(viewer)
    viewer.destroy()
    comm.Barrier()
    out = {}
    if comm.rank == 0:
        with open(path) as fh:
            text = fh.read().split("Summary of Stages:", 1)[1].split("\n")[2:]
        for line in text:
            if ":" not in line or not line.strip():
                break
            name, numbers = line.split(":", 1)[1].rsplit(":", 1)
            v = numbers.split()
            out[name.strip()] = {"seconds": float(v[0]), "messages": float(v[4]), "message_bytes": float(v[6]),
                                 "reductions": float(v[8])}
        os.unlink(path)
    return out


#: The pipeline's stages and the two solves (their own PETSc log stages within ``extremes``).
LOG_STAGES = ("assembly", "multigrid_matrix", "components", "matrix", "results", "lambda_min", "lambda_max",
              "extremes")


def stage_reductions(log: dict, solves: dict, repeats: int) -> dict:
    """Global reductions a run by stage: PETSc's (its log) plus the Lanczos run's own mpi4py
    allreduces (``own_reductions``, not in PETSc's log), and the whole run's."""
    out = {k: log[k]["reductions"] / repeats for k in LOG_STAGES if k in log}
    own = max((s.get("own_reductions", 0) for s in solves.values() if s.get("method") == "lanczos"), default=0)
    if own:
        key = "lambda_max" if "lambda_max" in out else "extremes"
        out[key] = out.get(key, 0.0) + own
    out["run"] = sum(v["reductions"] for v in log.values()) / repeats + own
    return out


# -- the driver: every size in a fresh process ---------------------------------------------------

def child_env() -> dict:
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    env.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")  # more ranks than cores: a waiting rank yields its core
    if os.geteuid() == 0:
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def run_child(cmd: list[str], json_out: str, timeout: float) -> str | None:
    """Run one benchmark child that writes ``json_out``; None when it did, else why not."""
    try:
        proc = subprocess.run(cmd, env=child_env(), timeout=timeout, capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        return f"timed out after {timeout} s"
    if proc.returncode != 0:
        return f"exit {proc.returncode}: {proc.stderr.strip()[-500:]}"
    return None if os.path.getsize(json_out) > 0 else "no output"


def drive(args) -> None:
    import _util

    rows = []
    ranks = [int(r) for r in args.ranks.split(",")]
    ns = [int(v) for v in args.n.split(",")]
    for n in ns:
        for r in ranks:
            with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tmp:
                path = tmp.name
            cmd = [*args.mpiexec.split(), "-n", str(r), sys.executable, os.path.abspath(__file__), "--one",
                   "--dim", str(args.dim), "--n", str(n), "--jitter", repr(args.jitter), "--tol", repr(args.tol),
                   "--kernel", args.kernel, "--h-over-dr", repr(args.h_over_dr), "--repeats", str(args.repeats),
                   "--json-out", path]
            print(f"  d = {args.dim}, n = {n}, {r} rank(s): {' '.join(cmd[:4])} ... --one", flush=True)
            t0 = time.perf_counter()
            failed = run_child(cmd, path, args.timeout)
            if failed:
                print(f"    failed ({failed}) after {time.perf_counter() - t0:.0f} s", flush=True)
                rows.append({"dim": args.dim, "n": n, "ranks": r, "failed": failed})
            else:
                with open(path) as fh:
                    rows.append(json.load(fh))
                print("    " + format_row(rows[-1], rows), flush=True)
            os.unlink(path)
    ok = [row for row in rows if "failed" not in row]
    print_table(ok, args)
    print_rank_table(ok)
    tag = f"scaling-d{args.dim}-j{args.jitter:g}" + (f"-{args.tag}" if args.tag else "")
    out = {"args": vars(args), "machine": ok[0]["machine"] if ok else _util_machine_safe(), "rows": rows}
    _util.write_json(_util.out_path(tag + ".json"), out)
    _util.write_csv(_util.out_path(tag + ".csv"), [flat(row, ok) for row in ok])
    if ok:
        plot([_util.out_path(tag + ".json")], _util.out_path(tag + ".png"))
    print(f"written benchmarks/out/{tag}.json, {tag}.csv" + (f", {tag}.png" if ok else ""))


def _util_machine_safe():
    import _util

    try:
        return _util.machine()
    except Exception:  # only for the stamp
        return {}


def speedup(row, rows):
    one = [r for r in rows if r["N"] == row["N"] and r["ranks"] == 1 and r.get("dim") == row.get("dim")]
    return one[0]["total_s"] / row["total_s"] if one and row["ranks"] != 1 else float("nan")


def flat(row, rows) -> dict:
    out = {k: row[k] for k in ("dim", "n", "N", "jitter", "tol", "ranks", "nnz", "nnz_per_row")}
    out.update({f"{k}_s": v for k, v in row["stages_s"].items()})
    out.update({"total_s": row["total_s"], "speedup_vs_1_rank": speedup(row, rows), "peak_mb": row["peak_mb"],
                "base_mb": row["base_mb"], "share_mb": row["share_mb"], "peak_over_share": row["peak_over_share"],
                "target_mb": row["target_mb"], "fits_target": row["fits_target"],
                "lambda_min_method": row["methods"].get("lambda_min"),
                "condition_number": row["condition_number"],
                "condition_number_exact": row.get("condition_number_exact"), "kappa_error": row.get("kappa_error")})
    return out


HEADER = (f"{'d':>2}{'n':>6}{'N':>9}{'R':>3}{'nnz/row':>8}{'assembly':>9}{'compon.':>8}{'extremes':>9}"
          f"{'total s':>9}{'speedup':>8}{'peak MB':>9}{'base':>6}{'share':>7}{'peak/sh':>8}{'fits':>5}"
          f"{'κ':>15}{'err (20)':>10}  λ_min method")


def format_row(row, rows) -> str:
    t = row["stages_s"]
    err = row.get("kappa_error")
    return (f"{row['dim']:2d}{row['n']:6d}{row['N']:9d}{row['ranks']:3d}{row['nnz_per_row']:8.1f}"
            f"{t.get('assembly', float('nan')):9.2f}{t.get('components', float('nan')):8.2f}"
            f"{t.get('extremes', float('nan')):9.2f}{row['total_s']:9.2f}"
            f"{_or_dash(speedup(row, rows), '8.2f')}{row['peak_mb']:9.0f}{row['base_mb']:6.0f}{row['share_mb']:7.0f}"
            f"{row['peak_over_share']:8.1f}{'yes' if row['fits_target'] else 'no':>5}"
            f"{row['condition_number']:15.9g}{('%+10.1e' % err) if err is not None else '         —'}  "
            f"{row['methods'].get('lambda_min', '?')}")


def _or_dash(value, spec):
    return format(value, spec) if value == value else format("—", ">" + spec.split(".")[0])


def print_table(rows, args) -> None:
    if not rows:
        print("no run succeeded")
        return
    m = rows[0]["machine"]
    print(f"\nscaling: d = {args.dim}, jitter {args.jitter}, {args.kernel}, h/δr = {args.h_over_dr:g}, periodic, "
          f"solve.tol {args.tol:g}, medians of {args.repeats}; {m.get('date_utc')}, {m.get('host')}, "
          f"{m.get('cpus')} cores, {m.get('memory_gb')} GB")
    print("seconds per stage (slowest rank); memory in MB per rank: peak = largest rank's ru_maxrss, base = an idle "
          f"process's, share = {BYTES_PER_NONZERO} B × nnz / R; fits: peak ≤ {TARGET_FACTOR:g} × share + "
          f"{TARGET_EXTRA_MB:g} MB")
    print(HEADER)
    for row in sorted(rows, key=lambda r: (r["N"], r["ranks"])):
        print(format_row(row, rows))


RANK_STAGES = (("assembly", "assembly"), ("components", "components"), ("matrix", "matrix"),
               ("lambda_min", "λ_min"), ("lambda_max", "λ_max"))


def kappa_gap(row, rows) -> float:
    """|κ on R ranks / κ on 1 rank − 1| for the same set (NaN without a 1-rank row)."""
    one = [r for r in rows if r["N"] == row["N"] and r["ranks"] == 1 and r.get("dim") == row.get("dim")]
    return abs(row["condition_number"] / one[0]["condition_number"] - 1) if one else float("nan")


def print_rank_table(rows) -> None:
    """Where the time goes per rank: per stage the seconds (slowest rank) and the global reductions
    (PETSc's log + the Lanczos run's own), the halo of a product of -L (8 bytes a ghost entry,
    all ranks and the largest rank's), and κ against the 1-rank run."""
    rows = [r for r in rows if "reductions" in r]
    if not rows:
        return
    print("\nper rank: seconds (slowest rank) / global reductions per stage; halo = 8 B × ghost entries a "
          "product of -L (all ranks, largest rank); |Δκ| against 1 rank")
    head = "".join(f"{label:>16}" for _, label in RANK_STAGES)
    print(f"{'d':>2}{'N':>9}{'R':>3}{head}{'halo all':>11}{'halo max':>10}{'run red.':>9}{'|Δκ|':>9}")
    for row in sorted(rows, key=lambda r: (r["dim"], r["N"], r["ranks"])):
        t, red = row["stages_s"], row["reductions"]
        cells = "".join(f"{t.get(k, float('nan')):9.2f} /{red.get(k, 0):5.0f}" for k, _ in RANK_STAGES)
        print(f"{row['dim']:2d}{row['N']:9d}{row['ranks']:3d}{cells}{row['halo_bytes_total'] / 2**20:9.2f}MB"
              f"{row['halo_bytes_max'] / 2**10:8.0f}kB{red['run']:9.0f}{kappa_gap(row, rows):9.1e}")
    worst = max((kappa_gap(r, rows) for r in rows if r["ranks"] > 1), default=float("nan"))
    print(f"κ across ranks: largest |κ_R/κ_1 − 1| = {worst:.1e} ({'within' if worst <= 1e-10 else 'NOT within'} 1e-10)")


def plot_ranks(paths, out_png) -> None:
    """Seconds per stage, halo bytes and reductions against the number of ranks, one line a set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = []
    for path in paths:
        with open(path) as fh:
            rows += [r for r in json.load(fh)["rows"] if "failed" not in r and "reductions" in r]
    sets = sorted({(r["dim"], r["N"]) for r in rows})
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    for i, key in enumerate(sets):
        mine = sorted((r for r in rows if (r["dim"], r["N"]) == key), key=lambda r: r["ranks"])
        ranks = [r["ranks"] for r in mine]
        label = f"{key[0]}-D N = {key[1]:.3g}"
        for stage, ls in (("total", "-"), ("assembly", ":"), ("lambda_min", "--"), ("lambda_max", "-.")):
            y = [r["total_s"] if stage == "total" else r["stages_s"].get(stage, float("nan")) for r in mine]
            axes[0].plot(ranks, y, ls=ls, marker="o" if stage == "total" else None, color=f"C{i}",
                         label=f"{label}: {stage}")
        axes[1].plot(ranks, [r["halo_bytes_max"] / 2**10 for r in mine], marker="o", color=f"C{i}",
                     label=f"{label}: largest rank")
        axes[1].plot(ranks, [r["halo_bytes_total"] / 2**10 for r in mine], ls=":", color=f"C{i}",
                     label=f"{label}: all ranks")
        axes[2].plot(ranks, [r["reductions"]["run"] for r in mine], marker="o", color=f"C{i}", label=label)
    titles = ("seconds (slowest rank); 3–8 ranks oversubscribed on 2 cores", "halo of one product of -L, kB",
              "global reductions a run (PETSc's log + Lanczos)")
    for ax, title in zip(axes, titles):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("ranks")
        ax.set_title(title, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    axes[0].set_yscale("log")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


# -- plots of several driver runs ------------------------------------------------------------------

def plot(paths, out_png, stages=()) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import _util

    series = {}
    for path in paths:
        with open(path) as fh:
            data = json.load(fh)
        for row in data["rows"]:
            if "failed" in row:
                continue
            key = (row["dim"], row["jitter"], row["ranks"])
            series.setdefault(key, []).append(row)
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(12, 4.8))
    for i, (key, rows) in enumerate(sorted(series.items())):
        rows.sort(key=lambda r: r["N"])
        dim, jitter, ranks = key
        N = [r["N"] for r in rows]
        label = f"{dim}-D, jitter {jitter:g}, {ranks} rank{'s' if ranks > 1 else ''}"
        colour, marker = f"C{i}", "os^vD<>"[i % 7]
        total = [r["total_s"] for r in rows]
        p, _ = _util.fit_exponent(N, total)
        ax_t.plot(N, total, marker=marker, color=colour, label=f"{label}: total ∝ N^{p:.2f}")
        for stage, ls in zip(stages, (":", "--", "-.", (0, (1, 3)))):
            y = [r["stages_s"].get(stage, float("nan")) for r in rows]
            q, _ = _util.fit_exponent(N, y)
            ax_t.plot(N, y, ls=ls, color=colour, alpha=0.7, label=f"  {stage} ∝ N^{q:.2f}")
        peak = [r["peak_mb"] for r in rows]
        p, _ = _util.fit_exponent(N, peak)
        q, _ = _util.fit_exponent(N, [r["peak_mb"] - r["base_mb"] for r in rows])
        ax_m.plot(N, peak, marker=marker, color=colour, label=f"{label}: peak ∝ N^{p:.2f} (peak − base ∝ N^{q:.2f})")
        share = [r["share_mb"] for r in rows]
        ax_m.plot(N, [TARGET_FACTOR * s + TARGET_EXTRA_MB for s in share], ls=":", color=colour, alpha=0.7,
                  label=f"  target {TARGET_FACTOR:g}×share+{TARGET_EXTRA_MB:g} MB")
    for ax, ylabel in ((ax_t, "seconds (median, slowest rank)"), (ax_m, "peak resident MB per rank (largest rank)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("N particles")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    stamp = ""
    try:
        with open(paths[0]) as fh:
            stamp = json.load(fh).get("machine", {}).get("date_utc", "")
    except (OSError, ValueError):
        pass
    fig.suptitle(f"sph_slepc scaling: the whole run and peak memory against N ({stamp})", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--dim", type=int, default=2, choices=(1, 2, 3))
    ap.add_argument("--n", default=None, help="comma-separated cells per direction (default: N ≈ 1e4, 1e5, 1e6)")
    ap.add_argument("--jitter", type=float, default=0.0)
    ap.add_argument("--tol", type=float, default=1e-6, help="solve.tol (the error wanted)")
    ap.add_argument("--kernel", default="wendland-c2")
    ap.add_argument("--h-over-dr", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--ranks", default="1,2", help="rank counts of the driver (comma-separated)")
    ap.add_argument("--mpiexec", default="mpiexec", help="launcher of the children")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per child")
    ap.add_argument("--tag", default="", help="appended to the output names (a run overwrites an earlier one "
                    "of the same dim, jitter and tag)")
    ap.add_argument("--one", action="store_true", help="run one size in this process (under mpiexec)")
    ap.add_argument("--json-out", help="--one: where to write the row")
    ap.add_argument("--plot", nargs="+", metavar="JSON", help="draw these driver outputs, compute nothing")
    ap.add_argument("--png", help="--plot: output file (default benchmarks/out/scaling.png)")
    ap.add_argument("--stages", help="--plot: stages drawn as well, e.g. assembly,extremes")
    ap.add_argument("--plot-ranks", nargs="+", metavar="JSON", help="draw seconds per stage, halo and reductions "
                    "against ranks from these driver outputs (with --png), and print their per-rank table")
    args = ap.parse_args()
    if args.plot_ranks:
        import _util

        out = args.png or _util.out_path("scaling-ranks.png")
        plot_ranks(args.plot_ranks, out)
        rows = []
        for path in args.plot_ranks:
            with open(path) as fh:
                rows += [r for r in json.load(fh)["rows"] if "failed" not in r]
        print_rank_table(rows)
        print(f"written {out}")
        return
    if args.plot:
        import _util

        out = args.png or _util.out_path("scaling.png")
        plot(args.plot, out, [v for v in (args.stages or "").split(",") if v])
        print(f"written {out}")
        return
    if args.one:
        if args.n is None or "," in args.n:
            ap.error("--one needs a single --n")
        args.n = int(args.n)
        args.json_out = args.json_out or os.devnull
        run_one(args)
        return
    launched = max(int(os.environ.get(v, "1")) for v in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE"))
    if launched > 1:
        ap.error("the driver starts its own mpiexec for every size: run it without mpiexec "
                 "(or run one size by hand with --one)")
    args.n = args.n or DEFAULT_N.get(args.dim, "10000,100000,1000000")
    drive(args)


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    main()
