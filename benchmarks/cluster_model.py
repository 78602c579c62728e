"""The scaling model (``sph_slepc.solve.scaling_model``) against the 1–8-rank measurements of
``benchmarks/scaling.py --ranks 1,2,4,8``, and its strong- and weak-scaling tables up to N = 10⁹
on 4 096 ranks (docs/cluster.md).

    ./run.sh python benchmarks/cluster_model.py --network                     # α, β of this machine (ping-pong)
    ./run.sh python benchmarks/cluster_model.py --check benchmarks/out/scaling-d2-j0.2-ranks.json \\
        benchmarks/out/scaling-d3-j0.2-ranks.json --alpha 1e-6 --beta 3e9     # predicted against measured
    ./run.sh python benchmarks/cluster_model.py --tables                      # strong and weak scaling

``--network`` times 8-byte and 8 MiB messages between 2 ranks (a fresh ``mpiexec -n 2``; medians
of round trips): α = half a small round trip, β = bytes / (half a large round trip − α).
``--check`` predicts every measured row on a machine of ``--cores`` cores (ranks past them share
them) and α, β given, with the core speed of each set taken from its own 1-rank row (the model's
1-rank whole run over the measured one), so the 2–8-rank rows are predictions, not fits.
Each writes benchmarks/out/cluster-model-{network,check,tables}.{json,csv} (the flags given) and
prints Markdown tables; ``--tables`` uses the model's InfiniBand unless ``--alpha``/``--beta`` say otherwise.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
STRONG_RANKS = (1, 4, 16, 64, 256, 1024, 4096)
WEAK_PER_RANK = 244_141  # 3-D: 62.5³; N = 10⁹ on 4 096 ranks
STAGES = ("assembly", "components", "matrix", "lambda_min", "lambda_max", "output")


def _case(dim, n, jitter=0.2, tol=1e-6):
    sys.path.insert(0, HERE)
    import _util
    from sph_slepc.kernels import make_kernel
    from sph_slepc.solve.methods import lambda_max_method, lambda_min_method

    case = _util.make_case(dim, n, jitter, tol)
    kernel = make_kernel("wendland-c2", dim, 2.0, case.particles.spacing)
    methods = {"lambda_min": lambda_min_method(case, kernel)[0], "lambda_max": lambda_max_method(case)[0]}
    return case, kernel, methods


def ping_pong() -> None:
    """Run under mpiexec -n 2: print α and β of this pair of ranks as JSON (rank 0)."""
    import time

    import numpy as np
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    other = 1 - comm.rank

    def round_trip(nbytes, repeats):
        buf = np.zeros(max(nbytes // 8, 1))
        times = []
        for _ in range(repeats):
            comm.Barrier()
            t0 = time.perf_counter()
            if comm.rank == 0:
                comm.Send(buf, dest=other)
                comm.Recv(buf, source=other)
            else:
                comm.Recv(buf, source=other)
                comm.Send(buf, dest=other)
            times.append(time.perf_counter() - t0)
        return float(np.median(times))

    small = round_trip(8, 2000) / 2
    big_bytes = 8 * 2**20
    big = round_trip(big_bytes, 40) / 2
    if comm.rank == 0:
        print(json.dumps({"alpha": small, "beta": big_bytes / max(big - small, 1e-12)}))


def measure_network() -> dict:
    env = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none", OMPI_MCA_rmaps_base_oversubscribe="1")
    if os.geteuid() == 0:
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    out = subprocess.run(["mpiexec", "-n", "2", sys.executable, os.path.abspath(__file__), "--ping-pong"],
                         capture_output=True, text=True, env=env, timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def check(paths, alpha, beta, cores) -> list[dict]:
    from sph_slepc.solve.scaling_model import Network, predict

    rows = []
    for path in paths:
        with open(path) as fh:
            rows += [r for r in json.load(fh)["rows"] if "failed" not in r]
    out = []
    for key in sorted({(r["dim"], r["n"]) for r in rows}):
        mine = sorted((r for r in rows if (r["dim"], r["n"]) == key), key=lambda r: r["ranks"])
        case, kernel, methods = _case(*key, jitter=mine[0]["jitter"], tol=mine[0]["tol"])
        base = Network(alpha=alpha, beta=beta, cores=cores)
        one_model = predict(case, kernel, 1, methods, base)
        measured_one = _measured_total(mine[0])
        speed = (one_model.total - one_model.stages["output"]) / measured_one
        net = Network(alpha=alpha, beta=beta, cores=cores, core_speed=speed)
        for r in mine:
            pred = predict(case, kernel, r["ranks"], methods, net)
            row = {"dim": key[0], "N": r["N"], "ranks": r["ranks"], "core_speed": speed,
                   "ghosts_max_measured": max(r["ghosts_per_rank"]), "ghosts_model": pred.ghosts,
                   "reductions_measured": r["reductions"]["run"], "reductions_model": pred.reductions,
                   "total_measured": _measured_total(r), "total_model": pred.total - pred.stages["output"]}
            for stage in ("assembly", "components", "lambda_min", "lambda_max"):
                row[f"{stage}_measured"] = r["stages_s"].get(stage, float("nan"))
                row[f"{stage}_model"] = pred.stages[stage]
            out.append(row)
    print(f"\npredicted against measured: α = {alpha:.3g} s, β = {beta:.3g} B/s, {cores} cores; core speed of each "
          "set from its 1-rank row; seconds model / measured (the run without output; the pipeline's stages)")
    print("| set | ranks | assembly | λ_min | λ_max | whole run | ghosts a rank (largest) | reductions |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in out:
        print(f"| {row['dim']}-D N = {row['N']:.3g} (speed {row['core_speed']:.2f}) | {row['ranks']} | "
              + " | ".join(f"{row[f'{s}_model']:.3g} / {row[f'{s}_measured']:.3g}"
                           for s in ("assembly", "lambda_min", "lambda_max", "total"))
              + f" | {row['ghosts_model']:.0f} / {row['ghosts_max_measured']:.0f} | "
              f"{row['reductions_model']:.0f} / {row['reductions_measured']:.0f} |")
    return out


def _measured_total(row) -> float:
    """The measured run without the pipeline's theory and bookkeeping: the stages the model has."""
    t = row["stages_s"]
    return sum(t.get(k, 0.0) for k in ("assembly", "multigrid_matrix", "components", "matrix", "extremes"))


def tables(network) -> dict:
    from sph_slepc.solve.scaling_model import efficiency, limits, predict

    strong = []
    for n in (216, 464, 1000):  # N ≈ 10⁷, 10⁸, 10⁹
        case, kernel, methods = _case(3, n)
        for decomposition in ("slab", "cube"):
            one = predict(case, kernel, 1, methods, network, decomposition=decomposition)
            for P in STRONG_RANKS:
                pred = predict(case, kernel, P, methods, network, decomposition=decomposition)
                strong.append(_row(pred, one, decomposition, limits(pred), efficiency(one, pred)))
    weak = []
    one = None
    for P in STRONG_RANKS:
        n = round((WEAK_PER_RANK * P) ** (1 / 3))
        case, kernel, methods = _case(3, n)
        pred = predict(case, kernel, P, methods, network, decomposition="cube")
        one = one or pred
        weak.append(_row(pred, one, "cube", limits(pred), one.total / pred.total))
    for title, rows in (("strong scaling, 3-D jittered 0.2, tol 1e-6", strong),
                        ("weak scaling, 3-D, N/P ≈ 2.44·10⁵, cubes", weak)):
        print(f"\n{title} (α = {network.alpha:.3g} s, β = {network.beta:.3g} B/s)")
        print("| N | blocks | ranks | assembly | λ_min | λ_max | output | whole run | efficiency | GiB a rank | "
              "rank 0 GiB | 32-bit indices | what limits it |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in rows:
            print(f"| {r['N']:.3g} | {r['decomposition']} | {r['ranks']} | "
                  + " | ".join(_s(r[s]) for s in ("assembly", "lambda_min", "lambda_max", "output", "total"))
                  + f" | {r['efficiency']:.0%} | {r['memory_gib']:.3g} | {r['rank0_gib']:.3g} | "
                  f"{'no' if r['index_problem'] else 'yes'} | {'; '.join(r['limits']) or '—'} |")
    return {"network": vars(network), "strong": strong, "weak": weak}


def _row(pred, one, decomposition, why, eff) -> dict:
    row = {"N": pred.n_particles, "ranks": pred.ranks, "decomposition": decomposition, "total": pred.total,
           "efficiency": eff, "memory_gib": pred.memory_per_rank / 2**30, "rank0_gib": pred.memory_rank0 / 2**30,
           "ghosts": pred.ghosts, "levels": pred.levels, "reductions": pred.reductions,
           "index_problem": pred.index_problem, "limits": why}
    row.update({s: pred.stages[s] for s in STAGES})
    row.update({f"{s}_messages": pred.communication[s] for s in STAGES})
    return row


def _s(seconds: float) -> str:
    return f"{seconds:.3g} s" if seconds < 120 else f"{seconds / 60:.3g} min"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--network", action="store_true", help="measure α and β between 2 ranks here")
    ap.add_argument("--ping-pong", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--check", nargs="+", metavar="JSON", help="scaling.py driver outputs to predict")
    ap.add_argument("--alpha", type=float, default=None, help="latency (s); default: the model's InfiniBand")
    ap.add_argument("--beta", type=float, default=None, help="bandwidth (B/s); default: the model's InfiniBand")
    ap.add_argument("--cores", type=int, default=2, help="--check: cores of the machine measured")
    ap.add_argument("--tables", action="store_true", help="strong and weak scaling to N = 10⁹, 4 096 ranks")
    args = ap.parse_args()
    sys.path.insert(0, HERE)
    import _util
    from sph_slepc.solve.scaling_model import INFINIBAND, Network

    if args.ping_pong:
        ping_pong()
        return
    out = {}
    if args.network:
        out["network_here"] = measure_network()
        print(f"this machine, 2 ranks: α = {out['network_here']['alpha']:.3g} s, "
              f"β = {out['network_here']['beta']:.3g} B/s")
    net = Network(alpha=args.alpha or INFINIBAND.alpha, beta=args.beta or INFINIBAND.beta)
    if args.check:
        here = out.get("network_here", {})
        out["check"] = check(args.check, args.alpha or here.get("alpha", net.alpha),
                             args.beta or here.get("beta", net.beta), args.cores)
    if args.tables:
        out["tables"] = tables(net)
    if out:
        tag = "cluster-model-" + "-".join(k for k in ("network", "check", "tables") if getattr(args, k))
        _util.write_json(_util.out_path(tag + ".json"), out)
        rows = out.get("check", []) + out.get("tables", {}).get("strong", []) + out.get("tables", {}).get("weak", [])
        if rows:
            _util.write_csv(_util.out_path(tag + ".csv"), rows)
        print(f"written benchmarks/out/{tag}.json" + (f", {tag}.csv" if rows else ""))


if __name__ == "__main__":
    main()
