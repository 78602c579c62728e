"""κ of every snapshot of the real PySPH runs (cases/series/*.yaml), by single runs.

    ./run.sh python benchmarks/real_runs.py [--ranks 2] [--only NAME ...] [--surface-plots]

Each series case names a glob over a run folder (``particles.path``); for every file it matches
(in the order of PySPH's step counts) a copy of the case with the path set to that one file is
run as a user runs it, ``mpiexec -n RANKS python -m sph_slepc COPY --output OUT --quiet``, and its
results file read: N, n_surface, κ (and κ₂ = σ_max/σ_min of a non-symmetric operator) with its
relative error estimate, the whole run's wall seconds (from outside). t and the step count come
from the snapshot's own ``solver_data``. Prints the table in Markdown and writes
benchmarks/out/real-runs.{json,md}; with ``--surface-plots`` a PNG per Dirichlet snapshot of
the fluid and wall particles with the surface particles the run found.

``--paper-kernel`` adds, for the Taylor–Green series, the first and last snapshots with the
paper's operator (Wendland C2 at h/δr = 2, uniform volumes δr²) instead of the run's own kernel,
with ``particles.file_h: ignore`` (a PySPH file's own h, = δr here, is otherwise checked against
the case's h and refuses h/δr = 2).
"""
from __future__ import annotations

import argparse
import copy
import glob
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SERIES_CASES = os.path.join(ROOT, "cases", "series")
sys.path.insert(0, HERE)

from _util import out_path, run_child  # noqa: E402
from scaling import child_env  # noqa: E402


def snapshots(case_path: str, data: dict) -> list:
    """The files the series case's glob matches, sorted by PySPH's step count (the name)."""
    pattern = os.path.join(os.path.dirname(os.path.abspath(case_path)), data["particles"]["path"])
    files = sorted(glob.glob(pattern))
    if not files:
        raise SystemExit(f"real_runs: {case_path}: particles.path {data['particles']['path']} matches no file")
    return files


def snapshot_time(path: str) -> tuple[float, int]:
    """t and count of a PySPH snapshot (its ``solver_data`` attributes)."""
    import h5py

    with h5py.File(path, "r") as f:
        a = f["solver_data"].attrs
        return float(a["t"]), int(a["count"])


def run_one(case_path: str, data: dict, snapshot: str, ranks: int, mpiexec: str, tmp: str,
            time_of: str | None = None) -> dict:
    """One single run of the case on one snapshot (t from ``time_of``, default the snapshot); the row."""
    import h5py

    one = copy.deepcopy(data)
    one["particles"]["path"] = os.path.abspath(snapshot)
    one["name"] = f"{data.get('name', os.path.splitext(os.path.basename(case_path))[0])}-{os.path.basename(snapshot)}"
    one.setdefault("output", {})
    one["output"].update({"plots": False, "eigenvectors": False})
    import yaml

    case_copy = os.path.join(tmp, "case.yaml")
    with open(case_copy, "w") as fh:
        yaml.safe_dump(one, fh, sort_keys=False)
    out = os.path.join(tmp, "run.h5")
    cmd = [*mpiexec.split(), "-n", str(ranks), sys.executable, "-m", "sph_slepc", case_copy, "--output", out, "--quiet"]
    _, seconds = run_child(cmd, child_env(), os.path.join(ROOT, "src"), tmp,
                           f"real_runs: {case_path} on {os.path.basename(snapshot)}", tail=600)
    t, count = snapshot_time(time_of or snapshot)
    with h5py.File(out, "r") as f:
        a = f.attrs
        row = {"case": os.path.splitext(os.path.basename(case_path))[0], "snapshot": os.path.basename(time_of or snapshot),
               "t": t, "count": count, "N": int(a["n_particles"]),
               "n_surface": int(a["n_surface"]) if "n_surface" in a else 0,
               "kappa": float(a["condition_number"]),
               "estimate": float(a["condition_number_error_estimate"]),
               "lambda_min": float(a["lambda_min"].real if hasattr(a["lambda_min"], "real") else a["lambda_min"]),
               "lambda_max": float(a["lambda_max"].real if hasattr(a["lambda_max"], "real") else a["lambda_max"]),
               "seconds": round(seconds, 2), "ranks": ranks, "operator": str(a["operator"])}
        if "condition_number_2" in a:
            row["kappa_2"] = float(a["condition_number_2"])
            row["kappa_2_estimate"] = float(a["condition_number_2_error_estimate"])
        if "n_wall_particles_used" in a:
            row["n_wall_used"] = int(a["n_wall_particles_used"])
        if "particles/surface" in f and "particles/positions" in f:
            row["_surface"] = f["particles/surface"][()].astype(bool).tolist()
            row["_positions"] = f["particles/positions"][()].tolist()
    return row


def paper_kernel_row(case_path: str, data: dict, snapshot: str, ranks: int, mpiexec: str, tmp: str) -> dict:
    """The snapshot run with the paper's Wendland C2 at h/δr = 2 and V = δr² (``file_h: ignore``:
    the run's own h = δr is not the case's)."""
    paper = copy.deepcopy(data)
    paper["particles"]["volumes"] = "uniform"
    paper["particles"]["file_h"] = "ignore"
    paper["kernel"] = {"name": "wendland-c2", "h_over_dr": 2.0}
    row = run_one(case_path, paper, snapshot, ranks, mpiexec, tmp)
    row["case"] += " (Wendland C2, h/δr = 2, V = δr²)"
    return row


def surface_plot(row: dict, snapshot: str, path: str) -> None:
    """The fluid (grey), the wall array (black) and the surface particles found (red)."""
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.asarray(row["_positions"])
    s = np.asarray(row["_surface"])
    fig, ax = plt.subplots(figsize=(6, 6))
    with h5py.File(snapshot, "r") as f:
        for name in f["particles"]:
            if name != "fluid":
                w = f[f"particles/{name}/arrays"]
                ax.plot(w["x"][()], w["y"][()], ".", color="k", ms=1)
    ax.plot(x[~s, 0], x[~s, 1], ".", color="0.6", ms=2)
    ax.plot(x[s, 0], x[s, 1], ".", color="tab:red", ms=3)
    ax.set_aspect("equal")
    ax.set_title(f"{row['case']} t = {row['t']:g}: {int(s.sum())} surface particles (red)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def markdown(rows: list) -> str:
    """The table: case, snapshot, t, N, n_surface, κ (κ₂), estimate, seconds."""
    lines = ["| case | snapshot | t | N | n_surface | κ | estimate | κ₂ | seconds |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        k2 = f"{r['kappa_2']:.2f}" if "kappa_2" in r else ""
        lines.append(f"| {r['case']} | {r['snapshot']} | {r['t']:.4g} | {r['N']} | {r['n_surface']} | "
                     f"{r['kappa']:.2f} | {r['estimate']:.1e} | {k2} | {r['seconds']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--only", action="append", help="series case name (file stem), repeatable; default: all")
    ap.add_argument("--surface-plots", action="store_true", help="a PNG per Dirichlet snapshot in benchmarks/out")
    ap.add_argument("--paper-kernel", action="store_true",
                    help="Taylor–Green: also the first and last snapshots with Wendland C2 at h/δr = 2, V = δr²")
    args = ap.parse_args()
    import yaml

    paths = sorted(glob.glob(os.path.join(SERIES_CASES, "*.yaml")))
    if args.only:
        paths = [p for p in paths if os.path.splitext(os.path.basename(p))[0] in args.only]
    rows = []
    for case_path in paths:
        with open(case_path) as fh:
            data = yaml.safe_load(fh)
        for snapshot in snapshots(case_path, data):
            with tempfile.TemporaryDirectory() as tmp:
                row = run_one(case_path, data, snapshot, args.ranks, args.mpiexec, tmp)
            if args.surface_plots and row.get("_surface") and row["n_surface"]:
                surface_plot(row, snapshot, out_path(f"surface-{row['case']}-{row['count']:05d}.png"))
            row = {k: v for k, v in row.items() if not k.startswith("_")}
            rows.append(row)
            print(markdown([row]).splitlines()[-1], flush=True)
        periodic = data["particles"].get("box") and not data["particles"].get("walls")
        if args.paper_kernel and periodic and data["particles"].get("volumes") != "uniform":
            files = snapshots(case_path, data)
            for snapshot in (files[0], files[-1]):
                with tempfile.TemporaryDirectory() as tmp:
                    row = paper_kernel_row(case_path, data, snapshot, args.ranks, args.mpiexec, tmp)
                rows.append({k: v for k, v in row.items() if not k.startswith("_")})
                print(markdown([rows[-1]]).splitlines()[-1], flush=True)
    name = "real-runs" if not args.only else "real-runs-" + "-".join(args.only)
    with open(out_path(name + ".json"), "w") as fh:
        json.dump(rows, fh, indent=1)
    with open(out_path(name + ".md"), "w") as fh:
        fh.write(markdown(rows))
    print(markdown(rows))


if __name__ == "__main__":
    main()
