"""Case files run by two source trees alternately: this checkout against a baseline commit.

    git worktree add /tmp/base 190bc6a                   # the baseline's tree, once
    ./run.sh python benchmarks/ab_runs.py --baseline /tmp/base cases/a.yaml cases/b.yaml --rounds 3

Every run is a fresh ``mpiexec -n RANKS python -m sph_slepc CASE`` (the command a user types),
started by a small watcher process whose ``RUSAGE_CHILDREN`` peak is the largest rank's peak
resident memory of that run alone. The order alternates within each round (baseline, this; then
this, baseline), so that a slow spell of a shared machine falls on both. From each run's results
file: the whole run's wall (from outside), the stages' seconds (``solver/timings``), λ_min's and
λ_max's seconds and iterations, and κ. Prints every run and the medians with their ratio (this /
baseline); writes benchmarks/out/ab-runs.{csv,json}. Each tree's command line applies its own
process defaults (``runtime.py``) unless the environment this script starts in sets them.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _util import run_child  # noqa: E402
from scaling import child_env  # noqa: E402

#: The watcher: runs its arguments and prints the peak resident KiB of its largest descendant.
WATCHER = ("import resource, subprocess, sys\n"
           "code = subprocess.run(sys.argv[1:]).returncode\n"
           "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr)\n"
           "sys.exit(code)\n")
STAGES = ("assembly", "components", "matrix", "extremes")


def run_once(tree: str | None, case: str, ranks: int, mpiexec: str, extra: list[str]) -> dict:
    """One run of ``case`` by the sources under ``tree`` (None: this checkout's)."""
    import h5py

    src = os.path.join(tree, "src") if tree else os.path.join(os.path.dirname(HERE), "src")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run.h5")
        cmd = [sys.executable, "-c", WATCHER, *mpiexec.split(), "-n", str(ranks), sys.executable, "-m",
               "sph_slepc", case, "--output", out, "--quiet", *extra]
        proc, wall = run_child(cmd, child_env(), src, tmp, f"ab_runs: {case} by {tree or 'this checkout'}")
        peak_kib = int(proc.stderr.strip().splitlines()[-1])
        with h5py.File(out, "r") as f:
            timings = dict(f["solver/timings"].attrs)
            low, high = f["solver/lambda_min"].attrs, f["solver/lambda_max"].attrs
            row = {"wall_s": wall, "peak_gib": peak_kib / 2**20,
                   **{f"{s}_s": float(timings[s]) for s in STAGES if s in timings},
                   "lambda_min_s": float(low["seconds"]), "lambda_min_iterations": int(low["iterations"]),
                   "lambda_max_s": float(high["seconds"]), "lambda_max_iterations": int(high["iterations"]),
                   "lambda_max_method": str(high["method"]),
                   "condition_number": float(f.attrs["condition_number"])}
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("cases", nargs="+", help="case files (YAML)")
    ap.add_argument("--baseline", required=True, help="a checkout (e.g. a git worktree) of the baseline commit")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--petsc-options", default="", help="passed to every run, e.g. '-log_view' (quoted)")
    args = ap.parse_args()
    if not os.path.isdir(os.path.join(args.baseline, "src", "sph_slepc")):
        ap.error(f"--baseline {args.baseline}: no src/sph_slepc there (a checkout of the baseline commit)")
    cases = [os.path.abspath(c) for c in args.cases]
    trees = {"baseline": os.path.abspath(args.baseline), "this": None}
    runs = []
    for r in range(args.rounds):
        order = list(trees) if r % 2 == 0 else list(reversed(trees))
        for case in cases:
            for label in order:
                row = run_once(trees[label], case, args.ranks, args.mpiexec, args.petsc_options.split())
                row.update(case=os.path.basename(case), tree=label, round=r + 1)
                runs.append(row)
                print(f"{row['case']:<28} {label:<9} round {r + 1}: wall {row['wall_s']:7.2f} s, peak "
                      f"{row['peak_gib']:.3f} GiB, assembly {row.get('assembly_s', float('nan')):6.2f} s, "
                      f"components {row.get('components_s', float('nan')):5.2f} s, λ_min {row['lambda_min_s']:6.2f} s "
                      f"({row['lambda_min_iterations']} it), λ_max {row['lambda_max_s']:6.2f} s "
                      f"({row['lambda_max_iterations']}, {row['lambda_max_method']}), κ {row['condition_number']:.12g}",
                      flush=True)
    keys = ["wall_s", "assembly_s", "components_s", "lambda_min_s", "lambda_max_s", "peak_gib"]
    print(f"\nmedians of {args.rounds} rounds, {args.ranks} ranks (this / baseline)")
    print(f"{'case':<28}" + "".join(f"{k:>22}" for k in keys))
    summary = []
    for case in dict.fromkeys(r["case"] for r in runs):
        med = {t: {k: statistics.median(r[k] for r in runs if r["case"] == case and r["tree"] == t and k in r)
                   for k in keys if any(k in r for r in runs if r["case"] == case and r["tree"] == t)}
               for t in trees}
        cells = []
        for k in keys:
            b, t = med["baseline"].get(k), med["this"].get(k)
            cells.append("—" if b is None or t is None else f"{t:.3g}/{b:.3g} ({t / b:.2f})")
        print(f"{case:<28}" + "".join(f"{c:>22}" for c in cells))
        summary.append({"case": case, "medians": med})
    os.makedirs(os.path.join(HERE, "out"), exist_ok=True)
    base = os.path.join(HERE, "out", "ab-runs")
    with open(base + ".json", "w") as fh:
        json.dump({"baseline": trees["baseline"], "ranks": args.ranks, "rounds": args.rounds, "runs": runs,
                   "summary": summary}, fh, indent=1)
    with open(base + ".csv", "w") as fh:
        cols = ["case", "tree", "round", *keys, "lambda_min_iterations", "lambda_max_iterations",
                "lambda_max_method", "condition_number"]
        fh.write(",".join(cols) + "\n")
        for r in runs:
            fh.write(",".join(str(r.get(c, "")) for c in cols) + "\n")
    print(f"written {base}.json, {base}.csv")


if __name__ == "__main__":
    main()
