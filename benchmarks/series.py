"""The series command against its baselines: what a run per snapshot costs in one series, in a
process per snapshot (``python -m sph_slepc CASE.yaml`` once per file, as without ``series``), and
in a bare loop of ``run_case`` (no series file, no lines: the driver's own overhead).

    ./run.sh python benchmarks/series.py [--snapshots 8] [--n 40] [--repeat 3]

Serial (one rank).  Writes its snapshots (jittered 2-D n × n sets in PySPH HDF5, t out of name
order) to benchmarks/out/series/, prints a table of medians over ``--repeat`` and the ratios
against the process-per-snapshot baseline, and writes benchmarks/out/series.json.
"""
import argparse
import json
import os
import subprocess
import sys
import time

from sph_slepc.runtime import set_environment_defaults

set_environment_defaults()  # before NumPy is imported, as ``python -m sph_slepc`` does

import numpy as np  # noqa: E402
import yaml  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))
from particle_files import pysph_properties, write_pysph_hdf5  # noqa: E402

from _util import out_path  # noqa: E402


def write_snapshots(folder: str, count: int, n: int) -> list[str]:
    os.makedirs(folder, exist_ok=True)
    files = []
    for k in range(count):
        g = np.random.default_rng(k)
        x = np.stack(np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5, indexing="ij"), -1).reshape(-1, 2)
        x = x + g.uniform(-0.2, 0.2, x.shape)
        path = os.path.join(folder, f"snap_{k}.hdf5")
        write_pysph_hdf5(path, {"fluid": pysph_properties(x, {"m": np.ones(len(x)), "rho": np.ones(len(x))})},
                         t=0.1 * ((5 * k) % count))
        files.append(path)
    return files


def case_text(path: str) -> str:
    return yaml.safe_dump({"name": "bench-series", "particles": {"kind": "file", "path": path, "dim": 2,
                                                                 "spacing": 1.0, "volumes": "m/rho"},
                           "solve": {"tol": 1e-10}, "output": {"plots": False, "report": False}}, sort_keys=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--snapshots", type=int, default=8)
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    folder = out_path("series")
    files = write_snapshots(os.path.join(folder, "run"), args.snapshots, args.n)
    series_case = os.path.join(folder, "series.yaml")
    with open(series_case, "w") as fh:
        fh.write(case_text("run/*.hdf5"))
    singles = []
    for f in files:
        singles.append(os.path.join(folder, f"single-{os.path.basename(f)}.yaml"))
        with open(singles[-1], "w") as fh:
            fh.write(case_text(os.path.relpath(f, folder)))
    env = dict(os.environ)

    def processes():
        for case in singles:
            subprocess.run([sys.executable, "-m", "sph_slepc", case, "--quiet", "--output",
                            os.path.join(folder, "single.h5")], check=True, env=env)

    def series_process():
        subprocess.run([sys.executable, "-m", "sph_slepc", "series", series_case, "--quiet", "--output",
                        os.path.join(folder, "series.h5")], check=True, env=env)

    from mpi4py import MPI

    from sph_slepc.config import check_particles, load_case
    from sph_slepc.pipeline import run_case
    from sph_slepc.studies import series

    def loop():
        for case in singles:
            c = load_case(case, os.path.join(folder, "loop.h5"))
            check_particles(c)
            run_case(c, MPI.COMM_WORLD, quiet=True)

    def series_in_process():
        status = series.run_series(series.parse_args([series_case, "--quiet", "--output",
                                                      os.path.join(folder, "series-in.h5")]), MPI.COMM_WORLD)
        assert status == 0

    timings = {}
    for name, run in (("a process per snapshot", processes), ("series, one process", series_process),
                      ("run_case loop (in-process)", loop), ("series driver (in-process)", series_in_process)):
        seconds = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            run()
            seconds.append(time.perf_counter() - t0)
        timings[name] = float(np.median(seconds))
    base = timings["a process per snapshot"]
    loop_s = timings["run_case loop (in-process)"]
    print(f"{args.snapshots} snapshots of N = {args.n ** 2} (jittered 2-D, PySPH HDF5), 1 rank, medians of "
          f"{args.repeat}")
    print(f"{'method':32s} {'total s':>9s} {'s/snapshot':>11s} {'vs processes':>13s} {'vs loop':>8s}")
    for name, s in timings.items():
        print(f"{name:32s} {s:9.2f} {s / args.snapshots:11.3f} {s / base:13.3f} {s / loop_s:8.3f}")
    with open(out_path("series.json"), "w") as fh:
        json.dump({"snapshots": args.snapshots, "n_particles": args.n ** 2, "repeat": args.repeat,
                   "median_seconds": timings}, fh, indent=1)


if __name__ == "__main__":
    main()
