"""Scaling of the whole pipeline with N: seconds per stage and the error of κ against Eq. (20).

    ./run.sh python benchmarks/scaling.py --dim 2 --n 100,200,300
    mpiexec -n 2 .venv/bin/python benchmarks/scaling.py --dim 3 --n 20,30,40

Run it once per rank count (the script uses every rank it is started on); it prints a table and
writes benchmarks/out/scaling-d{dim}-r{ranks}.json.
"""
import argparse
import json
import os

from mpi4py import MPI

from sph_slepc.config import Case, KernelSpec, OutputSpec, SolveSpec
from sph_slepc.particles import Lattice
from sph_slepc.pipeline import run_case


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--n", default="100,200,300")
    ap.add_argument("--h-over-dr", type=float, default=2.0)
    ap.add_argument("--kernel", default="wendland-c2")
    ap.add_argument("--tol", type=float, default=1e-8)
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    rows = []
    for n in (int(v) for v in args.n.split(",")):
        case = Case(path="<scaling>", text="", name=f"scaling-d{args.dim}-n{n}",
                    particles=Lattice(args.dim, n), kernel=KernelSpec(args.kernel, args.h_over_dr),
                    solve=SolveSpec(tol=args.tol), theory="auto", output=OutputSpec(file=os.devnull))
        res = run_case(case, comm, quiet=True)
        exact = res.theory["condition_number_exact"]
        rows.append({"n": n, "N": res.n_particles, "nnz": res.nnz, "timings_s": res.timings,
                     "lambda_min_method": res.solves["lambda_min"]["method"],
                     "condition_number": res.condition_number, "condition_number_exact": exact,
                     "relative_error": res.condition_number / exact - 1})
        if comm.rank == 0:
            t = res.timings
            print(f"n = {n:5d}  N = {res.n_particles:8d}  assembly {t['assembly']:7.2f} s  "
                  f"λ_min {t['lambda_min']:7.2f} s ({rows[-1]['lambda_min_method']})  "
                  f"λ_max {t['lambda_max']:7.2f} s  κ = {res.condition_number:.10g}  "
                  f"error {rows[-1]['relative_error']:+.1e}", flush=True)
    if comm.rank == 0:
        out_dir = os.path.join(os.path.dirname(__file__), "out")
        os.makedirs(out_dir, exist_ok=True)
        out = os.path.join(out_dir, f"scaling-d{args.dim}-r{comm.size}.json")
        with open(out, "w") as fh:
            json.dump({"args": vars(args), "ranks": comm.size, "rows": rows}, fh, indent=1)
        print(f"written {out}")


if __name__ == "__main__":
    main()
