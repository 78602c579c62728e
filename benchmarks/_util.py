"""Helpers shared by the benchmark scripts (not part of the package): cases built like a case
file would, the output folder, CSV/JSON writing, the PETSc matrix gathered to a SciPy CSR on
rank 0, PETSc MatMult counting, medians and a machine stamp."""
from __future__ import annotations

import csv
import datetime
import json
import os
import platform
import time

import numpy as np

OUT_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "out")


def run_child(cmd: list, env: dict, src: str, cwd: str, what: str, tail: int = 400):
    """Run ``cmd`` with ``src`` first on its PYTHONPATH (that checkout's package); (the finished
    process, its wall seconds), or SystemExit naming ``what`` and the end of its stderr."""
    import subprocess

    env = dict(env)
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=cwd)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{what} failed (exit {proc.returncode}): {proc.stderr.strip()[-tail:]}")
    return proc, seconds


def out_path(name: str) -> str:
    """``benchmarks/out/NAME``, the folder made if missing (it is gitignored)."""
    os.makedirs(OUT_DIR, exist_ok=True)
    return os.path.join(OUT_DIR, name)


def make_case(dim: int, n: int, jitter: float = 0.0, tol: float = 1e-8, kernel: str = "wendland-c2",
              h_over_dr: float = 2.0, name: str = "bench", packing: str = "cubic"):
    """A periodic lattice case with the pipeline's defaults for everything but ``tol`` (the
    same objects a case file becomes: Case/KernelSpec/SolveSpec/OutputSpec)."""
    from sph_slepc.config import Case, KernelSpec, OutputSpec, SolveSpec
    from sph_slepc.particles import Lattice

    return Case(path=f"<{name}>", text="", name=name,
                particles=Lattice(dim, n, packing=packing, jitter=jitter),
                kernel=KernelSpec(kernel, h_over_dr), solve=SolveSpec(tol=tol), theory="auto",
                output=OutputSpec(file=os.devnull, plots=False))


def petsc_mat(assembled):
    """The PETSc Mat of ``solve.petsc.matrix.assemble_matrix``'s answer (today ``(mat, rows)``)."""
    return assembled[0] if isinstance(assembled, tuple) else assembled


def gather_csr(mat, root: int = 0):
    """The distributed PETSc AIJ matrix as one ``scipy.sparse.csr_matrix`` on ``root`` (None
    elsewhere)."""
    import scipy.sparse as sp

    comm = mat.getComm().tompi4py()
    indptr, indices, data = mat.getValuesCSR()
    parts = comm.gather((indptr.copy(), indices.copy(), data.copy()), root=root)
    if comm.rank != root:
        return None
    n = mat.getSize()[0]
    blocks = [sp.csr_matrix((d, i, p), shape=(len(p) - 1, n)) for p, i, d in parts]
    out = sp.vstack(blocks, format="csr") if len(blocks) > 1 else blocks[0]
    out.sort_indices()
    return out


_PROBES = [0]


def event_count(name: str) -> int:
    """How often PETSc's log event ``name`` ran on this rank, over every log stage (the pipeline
    logs each of its stages and solves as a stage of its own); PETSc's log must be on."""
    from petsc4py import PETSc

    _PROBES[0] += 1  # a stage of a new name is registered last: its id counts the stages so far
    stages = PETSc.Log.Stage(f"benchmark probe {_PROBES[0]}").id
    event = PETSc.Log.Event(name)
    return sum(int(event.getPerfInfo(stage)["count"]) for stage in range(stages + 1))


class MatMultCounter:
    """Counts PETSc ``MatMult`` calls on this rank (PETSc's log must be on: ``PETSc.Log.begin()``
    before anything is computed).  Every matrix counts, so a multigrid's coarse levels too."""

    def count(self) -> int:
        return event_count("MatMult")


def wall(comm, fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` timed after a barrier: (answer, seconds of the slowest rank)."""
    from mpi4py import MPI

    comm.Barrier()
    t0 = time.perf_counter()
    answer = fn(*args, **kwargs)
    return answer, comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)


def median(values) -> float:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else float("nan")


def write_csv(path: str, rows: list[dict]) -> None:
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in row.items()})


def write_json(path: str, obj) -> None:
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1, default=_jsonable)


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value)}")


def machine() -> dict:
    """When and where a benchmark ran, to quote beside its figures."""
    from petsc4py import PETSc
    from slepc4py import SLEPc

    import scipy

    try:
        mem_gb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError):
        mem_gb = float("nan")
    return {
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "host": platform.node(), "cpus": os.cpu_count(), "memory_gb": round(mem_gb, 1),
        "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
        "petsc": "%d.%d.%d" % PETSc.Sys.getVersion(), "slepc": "%d.%d.%d" % SLEPc.Sys.getVersion(),
    }


def fit_exponent(x, y) -> tuple[float, float]:
    """Least-squares ``y ≈ c x^p`` on log-log axes: (p, c); NaN with fewer than two points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan"), float("nan")
    p, logc = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
    return float(p), float(np.exp(logc))
