"""The stress suite: probes that push every stage to where naive code breaks, each checked
against an independent value, and a table of what held.

``python -m sph_slepc stress [--quick] [--output DIR] [--only WORD[,WORD]]`` runs them and writes
``DIR/stress.md`` and ``DIR/stress.json`` (default ``results/stress``); ``benchmarks/stress.py``
runs the heavy sizes.  Every probe drives the tool as a user does — a case file through
``load_case`` and ``run_case``, or the command line in a subprocess for exit codes, messages and
files — and compares what it did with a reference that does not use the code under test:

* Eq. (20) (``sph_slepc.theory``: one FFT of the stencil, no matrix, no eigensolver);
* a dense matrix summed over all pairs and periodic images by brute force, and LAPACK's
  ``eigvalsh`` (as ``tests/conftest.py``);
* scaling laws (κ does not depend on δr, λ ∝ 1/δr²), exit codes, stderr lines, file bytes.

Each row is ``pass``, ``FAIL`` or ``not yet`` (a behaviour the tool does not have yet, e.g. a
warning that double precision cannot deliver the requested accuracy).  Failures of probes listed
in :data:`KNOWN_DEFECTS` (defects in code being rewritten) are marked ``known`` and do not make
the exit status non-zero; any other failure does (exit 1).

In-process probes are collective over the communicator (run the command under ``mpiexec`` to
use more ranks; the outcome does not depend on their number); command-line probes run on rank 0.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import yaml

from ..arguments import parse_subcommand

PASS, FAIL, NOT_YET = "pass", "FAIL", "not yet"
EPS = float(np.finfo(float).eps)

#: Probes that fail because of a known defect; their rows still say FAIL (with the note), but do
#: not fail the run.
KNOWN_DEFECTS: dict = {
    # probe name -> [(words in the case, note)]; empty: every defect the suite found is fixed
}


def known_defect(probe: str, case: str) -> str:
    """The note of a known defect that explains this row failing, or ''."""
    for words, note in KNOWN_DEFECTS.get(probe, []):
        if words in case:
            return note
    return ""


@dataclass
class Outcome:
    """One row of the table."""

    family: str
    probe: str
    case: str
    expected: str
    observed: str
    status: str
    seconds: float = 0.0
    known: str = ""


@dataclass
class _Spec:
    family: str
    name: str
    fn: object
    cli: bool


PROBES: list[_Spec] = []


def _probe(family: str, name: str, cli: bool = False):
    def register(fn):
        PROBES.append(_Spec(family, name, fn, cli))
        fn.probe_name = name
        return fn

    return register


# ------------------------------------------------------------------------------------------
# the context: communicator, size class, a folder shared by the ranks
# ------------------------------------------------------------------------------------------
class Context:
    """What a probe needs: ``comm`` (in-process probes are collective over it), ``quick`` (the
    fast sizes) and a folder every rank sees (``path(name)``)."""

    def __init__(self, comm, quick: bool = True, folder: str | None = None, sizes: dict | None = None):
        self.comm, self.quick, self.sizes = comm, quick, dict(sizes or {})
        own = folder is None
        if own:
            folder = tempfile.mkdtemp(prefix="sph-stress-") if comm.rank == 0 else None
            folder = comm.bcast(folder, root=0)
        self.folder, self._own = folder, own
        self._count = itertools.count()

    def close(self):
        self.comm.Barrier()
        if self._own and self.comm.rank == 0:
            shutil.rmtree(self.folder, ignore_errors=True)

    def path(self, name: str) -> str:
        return os.path.join(self.folder, name)

    def fresh(self, stem: str = "case") -> str:
        """A new file name (the same sequence on every rank)."""
        return self.path(f"{stem}{next(self._count)}")

    def on_root(self, fn):
        """``fn()`` on rank 0, its value broadcast."""
        value = fn() if self.comm.rank == 0 else None
        request = self.comm.Ibarrier()  # the others wait without spinning a core
        while not request.Test():
            time.sleep(0.01)
        return self.comm.bcast(value, root=0)


def _lattice(dim, n, h=2.0, kernel="wendland-c2", solve=None, **particles):
    return {
        "particles": {"kind": "lattice", "dim": dim, "n": n, **particles},
        "kernel": {"name": kernel, "h_over_dr": h},
        "solve": dict(solve or {}),
        "output": {"plots": False},
    }


def _point_file(ctx: Context, x: np.ndarray) -> str:
    """Points written by rank 0 to a ``.vtu`` file every rank can read."""
    path = ctx.fresh("points") + ".vtu"

    def write():
        import meshio

        pts = np.zeros((len(x), 3))
        pts[:, : x.shape[1]] = x
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            meshio.write_points_cells(path, pts, [("vertex", np.arange(len(x))[:, None])])

    ctx.on_root(write)
    return path


def _file_case(ctx, x, h=2.0, box=None, solve=None):
    data = {
        "particles": {"kind": "file", "path": _point_file(ctx, x), "dim": x.shape[1], "spacing": 1.0},
        "kernel": {"name": "wendland-c2", "h_over_dr": h},
        "solve": dict(solve or {}),
        "output": {"plots": False},
    }
    if box is not None:
        data["particles"]["box"] = [float(b) for b in box]
    return data


def _case_file(ctx: Context, data, text: str | None = None) -> str:
    path = ctx.fresh() + ".yaml"
    ctx.on_root(lambda: open(path, "w").write(text if text is not None else yaml.safe_dump(data, sort_keys=False)))
    return path


@dataclass
class _Run:
    case: object
    results: object
    error: Exception | None
    said: str  # what the tool printed (rank 0) and any Python warnings

    @property
    def failed(self) -> str:
        return "" if self.error is None else f"{type(self.error).__name__}: {_one_line(self.error)}"


def _run(ctx: Context, data, petsc_options=None) -> _Run:
    """Load the case as a user's file and run it on ``ctx.comm``, catching what it raises and
    capturing what it says."""
    from ..config import load_case
    from ..pipeline import run_case

    path = _case_file(ctx, data)
    case = load_case(path)
    said = io.StringIO()
    results, error = None, None
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(said):
        warnings.simplefilter("always")
        try:
            results = run_case(case, ctx.comm, petsc_options, quiet=False)
        except Exception as exc:  # noqa: BLE001 - a probe reports what the tool did
            error = exc
    text = said.getvalue() + "".join(f"warning: {w.message}\n" for w in caught)
    return _Run(case, results, error, ctx.comm.bcast(text, root=0))


def _one_line(exc) -> str:
    lines = [s.strip() for s in str(exc).splitlines() if s.strip()]
    return (lines[0] + (f" … {lines[-1]}" if len(lines) > 1 else "")) if lines else type(exc).__name__


#: The pipeline's warning that rounding limits a solve's error (pipeline.py: ``warning: {k}: double
#: precision limits its relative error to about …``): the one warning the precision probes accept.
PRECISION_WARNING = "double precision limits its relative error"


def _warned(said: str) -> bool:
    """True when the tool said that double precision limits an eigenvalue's error (not merely
    that something warned)."""
    return any(line.lstrip().startswith("warning: ") and PRECISION_WARNING in line for line in said.splitlines())


# ------------------------------------------------------------------------------------------
# independent references
# ------------------------------------------------------------------------------------------
from ..operator.reference import dense_minus_laplacian  # noqa: E402  (all pairs, all images)


@dataclass
class _Dense:
    eigenvalues: np.ndarray
    n_zero: int

    @property
    def lambda_min(self):
        return float(self.eigenvalues[self.n_zero]) if self.n_zero < len(self.eigenvalues) else math.nan

    @property
    def lambda_max(self):
        return float(self.eigenvalues[-1])

    @property
    def kappa(self):
        return self.lambda_max / self.lambda_min


def _dense(kernel, positions, volume, box=None) -> _Dense:
    lam = np.linalg.eigvalsh(dense_minus_laplacian(kernel, positions, volume, box))
    zero = int(np.sum(np.abs(lam) <= 1e-9 * max(abs(lam[-1]), 1e-300)))
    return _Dense(lam, zero)


def _dense_of_case(case) -> _Dense:
    from ..kernels import make_kernel

    p = case.particles
    kernel = make_kernel(case.kernel.name, p.dim, case.kernel.h_over_dr, p.spacing)
    return _dense(kernel, p.positions(np.arange(p.n_particles)), p.volume, p.box)


def _exact(dim, n, h=2.0, kernel="wendland-c2", spacing=1.0, packing="cubic") -> np.ndarray:
    """All eigenvalues by Eq. (20)."""
    from .. import theory
    from ..kernels import make_kernel
    from ..particles import Lattice

    return theory.exact_spectrum(make_kernel(kernel, dim, h, spacing), Lattice(dim, n, spacing, packing=packing))


def _rel(a, b) -> float:
    return abs(a / b - 1.0) if b else math.inf


def _row(family, probe, case, expected, observed, ok) -> Outcome:
    return Outcome(family, probe, case, expected, observed, PASS if ok else FAIL)


# ------------------------------------------------------------------------------------------
# scale
# ------------------------------------------------------------------------------------------
@_probe("scale", "δr from 1e-8 to 1e8, perfect lattice")
def probe_scale_lattice(ctx):
    family, name = "scale", probe_scale_lattice.probe_name
    exact = _exact(2, 10)
    kappa, lmin, lmax = exact[-1] / exact[1], exact[1], exact[-1]
    rows = []
    for dr in (1e-8, 1e-4, 1.0, 1e4, 1e8):
        r = _run(ctx, _lattice(2, 10, spacing=dr))
        case = f"2-D 10×10 periodic, h/δr 2, δr = {dr:g}"
        expected = f"κ = {kappa:.12g} (20) to 1e-10; λ δr² = (20) at δr 1 to 1e-10"
        if r.error:
            rows.append(_row(family, name, case, expected, r.failed, False))
            continue
        e = [_rel(r.results.condition_number, kappa), _rel(r.results.lambda_min * dr**2, lmin),
             _rel(r.results.lambda_max * dr**2, lmax)]
        rows.append(_row(family, name, case, expected,
                         f"κ = {r.results.condition_number:.12g}; errors κ {e[0]:.1e}, λ_min δr² {e[1]:.1e}, "
                         f"λ_max δr² {e[2]:.1e}", max(e) <= 1e-10))
    return rows


@_probe("scale", "δr from 1e-8 to 1e8, disordered free surface")
def probe_scale_disordered(ctx):
    family, name = "scale", probe_scale_disordered.probe_name
    base = _lattice(2, 10, periodic=False, jitter=0.3, seed=3)
    ref = _dense_of_case(_run_case_only(ctx, base))
    rows = []
    for dr in (1e-8, 1.0, 1e8):
        data = _lattice(2, 10, periodic=False, jitter=0.3, seed=3, spacing=dr)
        r = _run(ctx, data)
        case = f"2-D 10×10 free surface, jitter 0.3, δr = {dr:g}"
        expected = f"κ = {ref.kappa:.12g} (dense, δr 1) to 1e-10; λ_min δr² likewise"
        if r.error:
            rows.append(_row(family, name, case, expected, r.failed, False))
            continue
        e = [_rel(r.results.condition_number, ref.kappa), _rel(r.results.lambda_min * dr**2, ref.lambda_min)]
        rows.append(_row(family, name, case, expected,
                         f"κ = {r.results.condition_number:.12g}; errors κ {e[0]:.1e}, λ_min δr² {e[1]:.1e}",
                         max(e) <= 1e-10))
    return rows


def _run_case_only(ctx, data):
    from ..config import load_case

    return load_case(_case_file(ctx, data))


# ------------------------------------------------------------------------------------------
# large condition numbers
# ------------------------------------------------------------------------------------------
def _kappa_rows(ctx, family, name, dim, sizes, tol=1e-10):
    rows = []
    for n in sizes:
        exact = _exact(dim, n)
        kappa = exact[-1] / exact[exact > 1e-12 * exact[-1]][0]
        t0 = time.perf_counter()
        r = _run(ctx, _lattice(dim, n, solve={"tol": tol}))
        dt = time.perf_counter() - t0
        case = f"{dim}-D n = {n} periodic (N = {n**dim}), tol {tol:g}"
        reach = EPS * kappa
        expected = (f"κ = {kappa:.10g} (20) to 100·tol, or a warning naming the reachable error "
                    f"(ε·κ ≈ {reach:.0e})")
        if r.error:
            status = NOT_YET if reach > tol and not _warned(r.said) else FAIL
            rows.append(Outcome(family, name, case, expected, f"{r.failed} ({dt:.1f} s), no warning"
                                if not _warned(r.said) else f"{r.failed} ({dt:.1f} s)", status, dt))
            continue
        err = _rel(r.results.condition_number, kappa)
        ok = err <= 100 * tol or (_warned(r.said) and err <= 10 * reach)
        rows.append(Outcome(family, name, case, expected,
                            f"κ = {r.results.condition_number:.10g}, error {err:.1e} ({dt:.1f} s)"
                            + (", warned" if _warned(r.said) else ""), PASS if ok else FAIL, dt))
    return rows


#: Sizes of the large-κ probes (``Context(sizes={"chain": [...], "grid": [...]})`` overrides).
#: n = 10⁵ is left to ``benchmarks/stress.py --chain 100000``: today it gives no answer after
#: 37 minutes (at n = 10⁴ λ_min alone runs to SLEPc's limit of 2N Davidson iterations).
CHAIN_SIZES = {"quick": (300, 1000), "heavy": (300, 1000, 3000, 10000)}
GRID_SIZES = {"quick": (40,), "heavy": (40, 100, 200, 300)}


@_probe("large κ", "large κ, 1-D chain")
def probe_large_kappa_1d(ctx):
    sizes = ctx.sizes.get("chain", CHAIN_SIZES["quick" if ctx.quick else "heavy"])
    rows = _kappa_rows(ctx, "large κ", probe_large_kappa_1d.probe_name, 1, sizes)
    if not ctx.quick:  # a loose tolerance tells precision from convergence
        rows += _kappa_rows(ctx, "large κ", probe_large_kappa_1d.probe_name, 1,
                            [n for n in sizes if 1000 <= n <= 10000], tol=1e-6)
    return rows


@_probe("large κ", "large κ, 2-D lattice")
def probe_large_kappa_2d(ctx):
    sizes = ctx.sizes.get("grid", GRID_SIZES["quick" if ctx.quick else "heavy"])
    return _kappa_rows(ctx, "large κ", probe_large_kappa_2d.probe_name, 2, sizes)


@_probe("large κ", "double precision limit")
def probe_precision_limit(ctx):
    """tol below ε·κ: the residual asked for is below the rounding of A x."""
    family, name = "large κ", probe_precision_limit.probe_name
    n, tol = 100, 1e-15
    exact = _exact(1, n)
    kappa = exact[-1] / exact[1]
    r = _run(ctx, _lattice(1, n, solve={"tol": tol}))
    case = f"1-D n = {n} periodic, κ = {kappa:.4g}, solve.tol {tol:g} (ε·κ = {EPS * kappa:.0e})"
    expected = "a warning that double precision cannot deliver tol, with the reachable error; never a silent wrong digit"
    warned = _warned(r.said)
    if r.error:
        observed = r.failed + ("" if warned else "; no warning about precision")
        return [Outcome(family, name, case, expected, observed, PASS if warned else NOT_YET)]
    err = _rel(r.results.condition_number, kappa)
    solves = r.results.solves
    # the errors against Eq. (20) within the estimates the tool reported beside its values
    errors = {"lambda_min": _rel(r.results.lambda_min, exact[1]), "lambda_max": _rel(r.results.lambda_max, exact[-1])}
    within = (err <= r.results.condition_number_error_estimate
              and all(errors[k] <= solves[k]["relative_error_estimate"] for k in errors))
    observed = (f"exit 0, κ error {err:.1e} (estimate {r.results.condition_number_error_estimate:.1e}); reported "
                + ", ".join(f"{k} {solves[k]['converged_reason']} at tol {solves[k]['tol']:g} with relative residual "
                            f"{solves[k]['relative_residual']:.1e}, error {errors[k]:.1e} (estimate "
                            f"{solves[k]['relative_error_estimate']:.1e})" for k in ("lambda_min", "lambda_max"))
                + ("; warned" if warned else "; no warning") + ("" if within else "; an error above its estimate"))
    status = PASS if warned and within else (FAIL if err > tol or not within else NOT_YET)
    return [Outcome(family, name, case, expected, observed, status)]


# ------------------------------------------------------------------------------------------
# the plateau
# ------------------------------------------------------------------------------------------
@_probe("plateau", "multiplicities of the full spectrum")
def probe_plateau(ctx):
    from .. import theory
    from ..kernels import make_kernel
    from ..particles import Lattice

    family, name = "plateau", probe_plateau.probe_name
    sets = [(2, 12, "cubic"), (2, 6, "hexagonal"), (3, 6, "cubic")]
    if not ctx.quick:
        sets += [(2, 40, "cubic"), (3, 10, "cubic"), (3, 5, "fcc")]
    rows = []
    for dim, n, packing in sets:
        kernel = make_kernel("wendland-c2", dim, 2.0)
        lattice = Lattice(dim, n, packing=packing)
        distinct = theory.exact_distinct(kernel, lattice)
        r = _run(ctx, _lattice(dim, n, packing=packing, solve={"spectrum": "full"}))
        case = f"{dim}-D {packing} n = {n} (N = {lattice.n_particles}), full spectrum"
        top = distinct.values[-1]
        expected = (f"{len(distinct.values)} distinct values with the multiplicities of (20) "
                    f"(top: {top:.10g} ×{distinct.multiplicities[-1]}); λ_max = top to 1e-10")
        if r.error:
            rows.append(_row(family, name, case, expected, r.failed, False))
            continue
        lam = r.results.eigenvalues
        values, mult = theory.distinct_values(lam, rtol=1e-9, atol=1e-9 * lam[-1])
        same = len(values) == len(distinct.values) and np.array_equal(mult, distinct.multiplicities)
        dev = float(np.max(np.abs(values - distinct.values))) / top if len(values) == len(distinct.values) else math.inf
        err_max = _rel(r.results.lambda_max, top)
        gap = (distinct.values[-1] - distinct.values[-2]) / top
        rows.append(_row(family, name, case, expected,
                         f"{len(values)} distinct, multiplicities {'equal' if same else 'DIFFER'}, "
                         f"values to {dev:.0e} λ_max; top ×{mult[-1]}, gap below it {gap:.1e}; "
                         f"λ_max (Krylov–Schur) error {err_max:.1e}",
                         same and dev <= 1e-10 and err_max <= 1e-10))
    return rows


# ------------------------------------------------------------------------------------------
# graphs that fall apart
# ------------------------------------------------------------------------------------------
def _block(m, origin=(0.0, 0.0)):
    g = np.stack(np.meshgrid(np.arange(m) + 0.5, np.arange(m) + 0.5, indexing="ij"), -1).reshape(-1, 2)
    return g + np.asarray(origin)


def _dense_of_points(x, h=2.0, box=None):
    from ..kernels import make_kernel

    x = np.asarray(x, float)
    if box is not None:
        x = np.mod(x, np.asarray(box, float))
    return _dense(make_kernel("wendland-c2", x.shape[1], h), x, 1.0, box)


@_probe("plateau", "λ_max by each rule of auto")
def probe_lambda_max_rules(ctx):
    """λ_max on each side of every rule of ``lambda_max_method: auto`` (pipeline.py): the error
    against a dense eigensolve within its estimate and the tolerance."""
    from ..particles.lattice import STRONG_JITTER

    family, name = "plateau", probe_lambda_max_rules.probe_name
    sets = [
        (f"2-D n = 24 periodic, jitter {STRONG_JITTER:g} (the threshold)", _lattice(2, 24, jitter=STRONG_JITTER, seed=3), 1e-8, "lanczos"),
        ("2-D n = 24 periodic, jitter 0.09 (below it)", _lattice(2, 24, jitter=0.09, seed=3), 1e-8, "krylovschur"),
        ("2-D 20² free surface, Dirichlet", _lattice(2, 20, periodic=False, free_surface="dirichlet"), 1e-10, "lanczos"),
        ("3-D 5³ fcc free surface, Neumann", _lattice(3, 5, periodic=False, packing="fcc"), 1e-8, "lanczos"),
        ("2-D 16² hexagonal free surface, Neumann", _lattice(2, 16, periodic=False, packing="hexagonal"), 1e-6, "krylovschur"),
        ("Taylor–Green 20², t = 0.3 (a plateau the solve does not resolve)",
         {"particles": {"kind": "taylor-green", "n": 20, "time": 0.3}, "kernel": {"name": "wendland-c2", "h_over_dr": 2.0},
          "output": {"plots": False}}, 1e-10, "krylovschur"),
    ]
    if ctx.quick:
        sets = sets[::2] + [sets[-1]]
    rows = []
    for case, data, tol, method in sets:
        data = dict(data, solve={"tol": tol})
        r = _run(ctx, data)
        expected = f"{method}, error within its estimate and tol {tol:g}"
        if r.error:
            rows.append(_row(family, name, case, expected, r.failed, False))
            continue
        dense = _dense_dirichlet(r.case)[0] if r.case.surface.dirichlet else _dense_of_case(r.case)
        s = r.results.solves["lambda_max"]
        err = _rel(r.results.lambda_max, dense.lambda_max)
        estimate = s["relative_error_estimate"]
        ok = s["method"].startswith(method) and err <= max(estimate, 1e-15) and err <= tol
        rows.append(_row(family, name, case, expected,
                         f"{s['method']}, error {err:.1e}, estimate {estimate:.1e}", ok))
    return rows


def _pysph_file(ctx: Context, x: np.ndarray, fields: dict) -> str:
    """Rank 0 writes ``x`` and ``fields`` in PySPH's HDF5 layout (``particles/fluid/arrays``)."""
    path = ctx.fresh("snapshot") + ".hdf5"

    def write():
        import h5py

        with h5py.File(path, "w") as f:
            f.create_group("solver_data").attrs["t"] = 0.0
            arrays = f.create_group("particles/fluid/arrays")
            for prop, data in {"x": x[:, 0], "y": x[:, 1], "z": np.zeros(len(x)), **fields}.items():
                arrays.create_dataset(prop, data=np.asarray(data, dtype=float)).attrs["stored"] = True

    ctx.on_root(write)
    return path


#: The series of ``probe_warm_lambda_max``: (n, jitter, per-particle volumes, tol).
WARM_TOP_SERIES = {
    "quick": [(20, 0.05, False, 1e-6), (20, 0.3, True, 1e-10), (20, 0.1, False, 1e-8), (20, 0.05, True, 1e-8)],
    "heavy": [(n, j, v, t) for n in (16, 24, 30) for j in (0.05, 0.1, 0.3) for v in (False, True)
              for t in (1e-6, 1e-8, 1e-10)],
}


@_probe("plateau", "λ_max of a series from the previous top")
def probe_warm_lambda_max(ctx):
    """A series of 4 snapshots of a jittered periodic set moved by a smooth field (files with gid,
    uniform or m/ρ volumes; a file's λ_max is certified by its residual alone), each run warm
    started from the one before: every λ_max within its estimate of the dense eigensolve, and the
    top solved for 2 values (``reduced``) wherever the dense top two of the snapshot and of the one
    before are at least 200 ``tol`` apart and λ_max moved by less than a quarter of the previous
    gap (the rule, docs/solvers.md §3, asks for 100 and a half: the margin is for the Ritz values)."""
    from ..config import load_case
    from ..kernels import make_kernel
    from ..operator.reference import dense_symmetrised
    from ..particles import Lattice
    from ..pipeline import run_case

    family, name = "plateau", probe_warm_lambda_max.probe_name
    kernel = make_kernel("wendland-c2", 2, 2.0, 1.0)
    rows = []
    for n, jitter, volumes, tol in WARM_TOP_SERIES["quick" if ctx.quick else "heavy"]:
        x0 = Lattice(2, n, jitter=jitter, seed=n + int(100 * jitter)).positions(np.arange(n * n))
        phase = 2 * np.pi * x0 / n
        previous, dense_before, errors, taken, expected_taken, failed = None, None, [], 0, 0, ""
        for k in range(4):
            x = np.mod(x0 + 0.03 * k * np.c_[np.sin(phase[:, 1]), np.cos(phase[:, 0])], n)
            fields = {"gid": np.arange(n * n)}
            if volumes:
                fields.update(m=np.full(n * n, 1000.0), rho=1000.0 * (1.0 + 0.1 * np.sin(2 * np.pi * x[:, 0] / n)))
            data = {"particles": {"kind": "file", "path": _pysph_file(ctx, x, fields), "dim": 2, "spacing": 1.0,
                                  "box": [float(n), float(n)], "volumes": "m/rho" if volumes else "uniform"},
                    "kernel": {"name": "wendland-c2", "h_over_dr": 2.0}, "solve": {"tol": tol},
                    "output": {"plots": False}}
            case = load_case(_case_file(ctx, data))
            try:
                results = run_case(case, ctx.comm, quiet=True, warm=previous, carry=True)
            except Exception as exc:  # noqa: BLE001 - a probe reports what the tool did
                failed = f"snapshot {k}: {type(exc).__name__}: {_one_line(exc)}"
                break
            previous = results.carried
            p = case.particles
            positions = p.positions(np.arange(p.n_particles))
            if volumes:
                dense = np.linalg.eigvalsh(dense_symmetrised(kernel, positions, p.volumes(np.arange(p.n_particles)),
                                                             p.box)[1])
            else:
                dense = np.linalg.eigvalsh(dense_minus_laplacian(kernel, positions, p.volume, p.box))
            s = results.solves["lambda_max"]
            errors.append((abs(s["value"] - dense[-1]), s["error_estimate"] + 64 * EPS * dense[-1]))
            taken += bool(s["reduced"])
            if dense_before is not None:
                gaps = [(d[-1] - d[-2]) / d[-1] for d in (dense_before, dense)]
                moved = abs(dense[-1] - dense_before[-1])
                expect = min(gaps) >= 200 * tol and moved < 0.25 * (dense_before[-1] - dense_before[-2])
                expected_taken += expect
                if expect and not s["reduced"]:
                    failed = f"snapshot {k}: solved for 3 values where the top two are {min(gaps):.1e} apart"
            dense_before = dense
        series = f"2-D {n}² jitter {jitter:g}, {'m/ρ' if volumes else 'uniform'} volumes, tol {tol:g}, 4 snapshots"
        expected = "every λ_max within its estimate (dense); 2 values wherever the top is 200 tol apart"
        worst = max((e / b for e, b in errors), default=math.inf)
        within = len(errors) == 4 and all(e <= b for e, b in errors)
        observed = failed or (f"error/estimate at most {worst:.2f}; reduced at {taken} of 3 warm snapshots "
                              f"({expected_taken} expected at least)")
        rows.append(_row(family, name, series, expected, observed, within and not failed))
    return rows


def _compare_dense(family, name, case, r, ref, rtol=1e-8):
    expected = (f"{ref.n_zero} component{'s' if ref.n_zero > 1 else ''}; λ_min = {ref.lambda_min:.10g}, "
                f"λ_max = {ref.lambda_max:.10g} (dense) to {rtol:g}")
    if r.error:
        return _row(family, name, case, expected, r.failed, False)
    res = r.results
    e = [_rel(res.lambda_min, ref.lambda_min), _rel(res.lambda_max, ref.lambda_max)]
    ok = max(e) <= rtol and res.n_components == ref.n_zero
    if res.eigenvalues is not None:
        e.append(float(np.max(np.abs(res.eigenvalues - ref.eigenvalues))) / ref.lambda_max)
        ok = ok and e[-1] <= 1e-9
    observed = (f"{res.n_components} component{'s' if res.n_components > 1 else ''}; errors λ_min {e[0]:.1e}, "
                f"λ_max {e[1]:.1e}" + (f", spectrum {e[2]:.1e}·λ_max" if len(e) > 2 else ""))
    return _row(family, name, case, expected, observed, ok)


@_probe("graphs", "two far-apart blocks")
def probe_two_blocks(ctx):
    family, name = "graphs", probe_two_blocks.probe_name
    x = np.concatenate([_block(5), _block(8, (1e6, -3e5))])
    r = _run(ctx, _file_case(ctx, x, solve={"spectrum": "full"}))
    return [_compare_dense(family, name, "5×5 and 8×8 blocks 10⁶ δr apart (file, free surface)", r, _dense_of_points(x))]


@_probe("graphs", "isolated particles")
def probe_isolated(ctx):
    family, name = "graphs", probe_isolated.probe_name
    x = np.concatenate([_block(7), [[40.0, 40.0], [-20.0, 3.0], [3.5, 30.0]]])
    r = _run(ctx, _file_case(ctx, x, solve={"spectrum": "full"}))
    return [_compare_dense(family, name, "7×7 block and 3 lone particles (file)", r, _dense_of_points(x))]


@_probe("graphs", "no neighbours at all")
def probe_no_neighbours(ctx):
    family, name = "graphs", probe_no_neighbours.probe_name
    rows = []
    for solve in ({}, {"extremes": False, "spectrum": "full"}):
        r = _run(ctx, _lattice(2, 6, h=0.4, solve=solve))
        what = "extremes" if not solve else "full spectrum only"
        case = f"2-D 6×6, h/δr 0.4 (support 0.8 δr < δr), {what}"
        expected = "a clear error: no non-zero eigenvalue exists (not 0, not ∞)"
        from ..config import CaseError
        from ..solve.petsc.eigen import NotConvergedError

        clear = isinstance(r.error, (NotConvergedError, CaseError))
        observed = r.failed if r.error else f"no error: λ_min = {r.results.lambda_min}, κ = {r.results.condition_number}"
        rows.append(_row(family, name, case, expected, observed, clear))
    return rows


@_probe("graphs", "the multigrid's matrix P_ρ on hostile sets")
def probe_truncated_multigrid(ctx):
    """The Davidson methods build their multigrid from P_ρ, the pairs within ρ: on sets with
    several components, lone particles, a near-coincident pair or few neighbours a particle it
    is used, or the run falls back to -L; either way λ_min and λ_max are -L's (dense)."""
    family, name = "graphs", probe_truncated_multigrid.probe_name
    blocks = np.concatenate([_block(5), _block(8, (1e6, -3e5)), [[40.0, 40.0], [-20.0, 3.0]]])
    pair = np.concatenate([_block(8), _block(8)[:1] + 1e-6])
    sparse = np.random.default_rng(7).uniform(0.0, 20.0, (400, 2))
    sets = [
        ("5×5 and 8×8 blocks and 2 lone particles (file), gd-hypre", blocks, None, 2.0, "gd-hypre"),
        ("8×8 and a copy of particle 0 at 1e-6 δr (file), gd-hypre", pair, None, 2.0, "gd-hypre"),
        ("400 uniform random points in a periodic 20² box, h/δr 1.2 (file), gd-hypre", sparse, (20.0, 20.0), 1.2,
         "gd-hypre"),
        ("the same, gd-gamg", sparse, (20.0, 20.0), 1.2, "gd-gamg"),
        ("5×5 and 8×8 blocks and 2 lone particles (file), davidson-hypre", blocks, None, 2.0, "davidson-hypre"),
        ("8×8 and a copy of particle 0 at 1e-6 δr (file), davidson-hypre", pair, None, 2.0, "davidson-hypre"),
        ("400 uniform random points in a periodic 20² box, h/δr 1.2 (file), davidson-hypre", sparse, (20.0, 20.0),
         1.2, "davidson-hypre"),
        ("the same, davidson-gamg", sparse, (20.0, 20.0), 1.2, "davidson-gamg"),
    ]
    rows = []
    for case, x, box, h, method in sets:
        r = _run(ctx, _file_case(ctx, x, h=h, box=box, solve={"tol": 1e-10, "lambda_min_method": method}))
        row = _compare_dense(family, name, case, r, _dense_of_points(x, h=h, box=box))
        if r.error is None:
            nnz = r.results.solves["lambda_min"]["pc_matrix_nnz"]
            row.observed += (f"; multigrid of P_ρ ({nnz / r.results.nnz:.2f} of the non-zeros)" if nnz > 0
                             else "; multigrid of -L (P_ρ left a particle under half its diagonal)")
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------------------
# hostile geometry
# ------------------------------------------------------------------------------------------
@_probe("geometry", "coincident and nearly coincident particles")
def probe_coincident(ctx):
    family, name = "geometry", probe_coincident.probe_name
    rows = []
    for offset in (0.0, 1e-12, 1e-6):
        x = np.concatenate([_block(6), _block(6)[:1] + offset])
        for box in (None, (6.0, 6.0)):
            r = _run(ctx, _file_case(ctx, x, box=box, solve={"spectrum": "full"}))
            case = f"6×6 {'periodic' if box else 'free'} + a copy of particle 0 at distance {offset:g} δr"
            if offset == 0.0:  # two particles at one place are no SPH set: the reader refuses them
                said = _one_line(r.error) if r.error is not None else "accepted"
                ok = r.error is not None and "same position" in str(r.error) and len(str(r.error).splitlines()) == 1
                rows.append(_row(family, name, case, "a one-line error naming the two particles", said, ok))
                continue
            rows.append(_compare_dense(family, name, case, r, _dense_of_points(x, box=box)))
    return rows


@_probe("geometry", "particles outside the periodic box")
def probe_outside_box(ctx):
    family, name = "geometry", probe_outside_box.probe_name
    x = _block(6)
    x[0] += [6.0, -12.0]
    x[1] += [-60.0, 0.0]
    x[2] += [600.0, 6e3]
    y = x.copy()
    y[3] = [0.0, 6.0]  # exactly on the box face
    exact = _exact(2, 6)
    rows = []
    for pts, what in ((x, "3 particles shifted by box multiples (±6 … 6000)"), (y, "and one exactly at x = L")):
        r = _run(ctx, _file_case(ctx, pts, box=(6.0, 6.0), solve={"spectrum": "full"}))
        case = f"6×6 periodic file, {what}"
        if pts is x:
            expected = f"the perfect 6×6 lattice: spectrum = (20), κ = {exact[-1] / exact[1]:.12g} to 1e-10"
            if r.error:
                rows.append(_row(family, name, case, expected, r.failed, False))
                continue
            dev = float(np.max(np.abs(r.results.eigenvalues - exact))) / exact[-1]
            err = _rel(r.results.condition_number, exact[-1] / exact[1])
            rows.append(_row(family, name, case, expected, f"spectrum to {dev:.0e}·λ_max, κ error {err:.1e}",
                             dev <= 1e-10 and err <= 1e-10))
        else:
            rows.append(_compare_dense(family, name, case, r, _dense_of_points(pts, box=(6.0, 6.0))))
    return rows


def _against_exact_spectrum(family, name, case, expected, r, exact):
    """A row: the run's full spectrum and κ against the exact spectrum (20), to 1e-10."""
    if r.error:
        return _row(family, name, case, expected, r.failed, False)
    dev = float(np.max(np.abs(r.results.eigenvalues - exact))) / exact[-1]
    err = _rel(r.results.condition_number, exact[-1] / exact[1])
    return _row(family, name, case, expected, f"spectrum to {dev:.0e}·λ_max, κ error {err:.1e}",
                dev <= 1e-10 and err <= 1e-10)


@_probe("geometry", "support larger than half the box, or than the box")
def probe_support_vs_box(ctx):
    family, name = "geometry", probe_support_vs_box.probe_name
    rows = []
    for dim, n, h in ((2, 2, 2.0), (2, 3, 2.0), (2, 4, 2.0), (2, 7, 2.0), (1, 3, 2.0), (1, 4, 3.0), (3, 3, 2.0)):
        exact = _exact(dim, n, h)
        r = _run(ctx, _lattice(dim, n, h=h, solve={"spectrum": "full"}))
        R = 2 * h
        case = f"{dim}-D n = {n} periodic, support {R:g} δr {'>' if R > n else '≤'} box {n}"
        expected = f"spectrum = (20) (every image summed), κ = {exact[-1] / exact[1]:.12g} to 1e-10"
        rows.append(_against_exact_spectrum(family, name, case, expected, r, exact))
    for m in (3, 5):  # the same through a particle file with a box (another neighbour search)
        exact = _exact(2, m)
        r = _run(ctx, _file_case(ctx, _block(m), box=(m, m), solve={"spectrum": "full"}))
        case = f"file: {m}×{m} points in a {m}×{m} box, support 4 δr > {'box' if 4 > m else 'half box'}"
        expected = f"spectrum = (20), κ = {exact[-1] / exact[1]:.12g} to 1e-10"
        rows.append(_against_exact_spectrum(family, name, case, expected, r, exact))
    return rows


@_probe("geometry", "h/δr from 0.5 to 6")
def probe_h_sweep(ctx):
    family, name = "geometry", probe_h_sweep.probe_name
    kernels = ["wendland-c2"] if ctx.quick else ["wendland-c2", "quintic-spline", "gaussian"]
    rows = []
    for kernel in kernels:
        for h in (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0):
            r = _run(ctx, _lattice(2, 12, h=h, kernel=kernel))
            case = f"2-D 12×12 periodic, {kernel}, h/δr = {h:g}"
            exact = _exact(2, 12, h, kernel)
            nonzero = exact[exact > 1e-12 * exact[-1]] if exact[-1] > 0 else exact[:0]
            if len(nonzero) == 0:
                from ..solve.petsc.eigen import NotConvergedError

                expected = "support ≤ δr: no neighbours, a clear error"
                rows.append(_row(family, name, case, expected, r.failed or "no error",
                                 isinstance(r.error, NotConvergedError)))
                continue
            kappa = exact[-1] / nonzero[0]
            expected = f"κ = {kappa:.12g} (20) to 1e-8"
            if r.error:
                rows.append(_row(family, name, case, expected, r.failed, False))
                continue
            err = _rel(r.results.condition_number, kappa)
            rows.append(_row(family, name, case, expected, f"κ = {r.results.condition_number:.12g}, error {err:.1e}",
                             err <= 1e-8))
    return rows


@_probe("geometry", "jitter up to 0.49 δr")
def probe_jitter(ctx):
    family, name = "geometry", probe_jitter.probe_name
    rows = []
    for dim, n, periodic in ((2, 12, True), (2, 12, False), (3, 5, True)):
        data = _lattice(dim, n, jitter=0.49, seed=7, periodic=periodic, solve={"spectrum": "full"})
        r = _run(ctx, data)
        case = f"{dim}-D n = {n} {'periodic' if periodic else 'free surface'}, jitter 0.49"
        rows.append(_compare_dense(family, name, case, r, _dense_of_case(r.case)))
    return rows


@_probe("geometry", "free surfaces with few neighbours")
def probe_free_surface(ctx):
    family, name = "geometry", probe_free_surface.probe_name
    rows = []
    for dim, n, h in ((1, 20, 0.75), (2, 10, 0.75), (2, 10, 1.0), (3, 5, 0.75)):
        r = _run(ctx, _lattice(dim, n, h=h, periodic=False, solve={"spectrum": "full"}))
        case = f"{dim}-D n = {n} free surface, h/δr {h:g} (support {2 * h:g} δr)"
        rows.append(_compare_dense(family, name, case, r, _dense_of_case(r.case)))
    return rows


def _dense_dirichlet(case) -> tuple[_Dense, int]:
    """The dense reduced matrix of ``free_surface: dirichlet`` and its surface count, the surface
    found by the divergence of position summed over all pairs (no tree, no blocks)."""
    from ..kernels import make_kernel

    p = case.particles
    kernel = make_kernel(case.kernel.name, p.dim, case.kernel.h_over_dr, p.spacing)
    x = p.positions(np.arange(p.n_particles))
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    divergence = -(p.volume * r * kernel.dw(r) * (r < kernel.support_radius)).sum(axis=1)
    keep = divergence >= 0.75 * p.dim
    a = dense_minus_laplacian(kernel, x, p.volume, p.box)[np.ix_(keep, keep)]
    return _Dense(np.linalg.eigvalsh(a), 0), int((~keep).sum())


@_probe("geometry", "Dirichlet free surfaces (p = 0 on the surface)")
def probe_dirichlet(ctx):
    family, name = "geometry", probe_dirichlet.probe_name
    rows = []
    for dim, n, h, jitter in ((1, 30, 1.0, 0.0), (2, 12, 1.0, 0.0), (2, 12, 2.0, 0.3), (3, 6, 1.5, 0.2)):
        r = _run(ctx, _lattice(dim, n, h=h, periodic=False, jitter=jitter, seed=3, free_surface="dirichlet",
                               solve={"spectrum": "full"}))
        case = f"{dim}-D n = {n}, h/δr {h:g}, jitter {jitter:g}, dirichlet"
        ref, n_surface = _dense_dirichlet(r.case)
        expected = f"{n_surface} surface particles; λ_min = {ref.eigenvalues[0]:.10g}, λ_max = {ref.lambda_max:.10g} (dense) to 1e-8"
        if r.error:
            rows.append(_row(family, name, case, expected, r.failed, False))
            continue
        res = r.results
        e = [_rel(res.lambda_min, ref.eigenvalues[0]), _rel(res.lambda_max, ref.lambda_max),
             float(np.max(np.abs(res.eigenvalues - ref.eigenvalues))) / ref.lambda_max]
        rows.append(_row(family, name, case, expected, f"{res.n_surface} surface particles; errors λ_min {e[0]:.1e}, "
                         f"λ_max {e[1]:.1e}, spectrum {e[2]:.1e}·λ_max",
                         res.n_surface == n_surface and max(e[:2]) <= 1e-8 and e[2] <= 1e-9))
    return rows


@_probe("geometry", "tiny sets")
def probe_tiny(ctx):
    family, name = "geometry", probe_tiny.probe_name
    rows = []
    from ..config import CaseError
    from ..solve.petsc.eigen import NotConvergedError

    r = _run(ctx, _file_case(ctx, np.array([[0.5, 0.5]])))
    rows.append(_row(family, name, "one particle (file)", "a clear error: no non-zero eigenvalue exists",
                     r.failed or "no error", isinstance(r.error, (NotConvergedError, CaseError))))
    exact = _exact(1, 2, 1.0)
    r = _run(ctx, _lattice(1, 2, h=1.0))
    expected = f"λ_min = λ_max = {exact[-1]:.12g} (20), κ = 1"
    if r.error:
        rows.append(_row(family, name, "1-D n = 2 periodic (N = 2)", expected, r.failed, False))
    else:
        err = max(_rel(r.results.lambda_min, exact[-1]), _rel(r.results.lambda_max, exact[-1]))
        rows.append(_row(family, name, "1-D n = 2 periodic (N = 2)", expected,
                         f"κ = {r.results.condition_number:.15g}, error {err:.1e}", err <= 1e-10))
    exact = _exact(1, 3, 1.0)
    r = _run(ctx, _lattice(1, 3, h=1.0))
    expected = f"κ = {exact[-1] / exact[1]:.12g} (20)"
    rows.append(_row(family, name, "1-D n = 3 periodic (N = 3)", expected,
                     r.failed or f"κ = {r.results.condition_number:.15g}",
                     r.error is None and _rel(r.results.condition_number, exact[-1] / exact[1]) <= 1e-10))
    return rows


# ------------------------------------------------------------------------------------------
# determinism (in-process part)
# ------------------------------------------------------------------------------------------
@_probe("determinism", "repeated runs")
def probe_repeat(ctx):
    family, name = "determinism", probe_repeat.probe_name
    data = _lattice(2, 16, jitter=0.3, seed=4)
    a, b = _run(ctx, data), _run(ctx, data)
    case = f"2-D 16×16 jitter 0.3, twice on {ctx.comm.size} rank{'s' if ctx.comm.size > 1 else ''}"
    if a.error or b.error:
        return [_row(family, name, case, "bit-identical κ, λ_min, λ_max", a.failed or b.failed, False)]
    va = (a.results.lambda_min, a.results.lambda_max, a.results.condition_number)
    vb = (b.results.lambda_min, b.results.lambda_max, b.results.condition_number)
    return [_row(family, name, case, "bit-identical κ, λ_min, λ_max",
                 f"κ {va[2]!r} and {vb[2]!r}: {'identical' if va == vb else 'DIFFER'}", va == vb)]


# ------------------------------------------------------------------------------------------
# the command line: exit codes, messages, files (rank 0, subprocesses)
# ------------------------------------------------------------------------------------------
#: Variables by which Open MPI / PMIx tell a process it is a rank of a running job: a command
#: launched from inside ``mpiexec`` must not inherit them (it would try to join that job).
_JOB_VARIABLES = ("PMIX_", "PMI_", "OMPI_COMM_WORLD", "OMPI_UNIVERSE", "OMPI_FILE_LOCATION", "OMPI_COMMAND",
                  "OMPI_APP_CTX", "OMPI_NUM_APP_CTX", "OMPI_FIRST_RANKS", "OMPI_MCA_ess", "OMPI_MCA_orte_",
                  "OMPI_MCA_pmix", "OMPI_MCA_initial_wdir", "OMPI_MCA_shmem_RUNTIME")


def _env() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(_JOB_VARIABLES)}
    return dict(env, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none",
                OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


def _command(args, ranks=None):
    cmd = [sys.executable, "-m", "sph_slepc", *args]
    if ranks:
        cmd = [shutil.which("mpiexec") or "mpiexec", "-n", str(ranks), *cmd]
    return cmd


def _cli(args, cwd, ranks=None, timeout=300):
    return subprocess.run(_command(args, ranks), cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=_env())


def _folder(ctx, stem):
    """A new folder for one command-line probe (rank 0 only)."""
    return tempfile.mkdtemp(prefix=stem + "-", dir=ctx.folder)


def _write(folder, name, data=None, text=None):
    path = os.path.join(folder, name)
    with open(path, "w") as fh:
        fh.write(text if text is not None else yaml.safe_dump(data, sort_keys=False))
    return path


def _stderr_line(done) -> tuple[bool, str]:
    lines = done.stderr.strip().splitlines()
    one = len(lines) == 1 and "Traceback" not in done.stderr
    return one, (lines[0] if len(lines) == 1 else f"{len(lines)} lines: " + " | ".join(lines[-2:]))[:300]


def _snapshot(folder):
    return {f: open(os.path.join(folder, f), "rb").read() for f in sorted(os.listdir(folder))
            if os.path.isfile(os.path.join(folder, f))}


def _files_written(folder, inputs) -> list:
    """Files under ``folder`` other than the inputs (empty folders do not count)."""
    out = []
    for root, _, files in os.walk(folder):
        out += [os.path.relpath(os.path.join(root, f), folder) for f in files]
    return sorted(set(out) - set(inputs))


def _read_h5(path):
    from ..output.results import read_results

    return read_results(path)


_GOOD = _lattice(2, 20)


@_probe("solver settings", "hostile solver settings", cli=True)
def probe_hostile_solver(ctx):
    family, name = "solver settings", probe_hostile_solver.probe_name
    folder = _folder(ctx, "solver")
    case = _write(folder, "case.yaml", _GOOD)
    done = _cli([case, "--output", "r.h5", "--quiet"], folder)
    if done.returncode != 0:
        return [_row(family, name, "a good run first", "exit 0", f"exit {done.returncode}: {done.stderr[-200:]}", False)]
    rows = []
    for opts in (["-eps_tol", "1e-20"], ["-eps_max_it", "1"], ["-eps_ncv", "1"], ["-eps_type", "nonsense"],
                 ["-lambda_min_st_type", "bogus"], ["-eps_tol", "abc"]):
        before = _snapshot(folder)
        done = _cli([case, "--output", "r.h5", "--quiet", *opts], folder)
        after = _snapshot(folder)
        one, line = _stderr_line(done)
        untouched = after == before
        ok = done.returncode in (1, 2) and one and untouched
        observed = (f"exit {done.returncode}; stderr {'one line' if one else 'NOT one line'}: {line}; "
                    f"earlier results {'untouched' if untouched else 'CHANGED'}")
        if done.returncode == 0:
            solver = _read_h5(os.path.join(folder, "r.h5"))["solver"]
            observed += "; reported " + ", ".join(
                f"{k} {solver[k]['converged_reason']} at tol {solver[k]['tol']:g} with relative residual "
                f"{solver[k]['relative_residual']:.1e}" for k in ("lambda_min", "lambda_max"))
            _cli([case, "--output", "r.h5", "--quiet"], folder)  # the good file back
        rows.append(_row(family, name, "2-D 20×20, CLI " + " ".join(opts),
                         "a clear error (one line), exit 1 or 2, the earlier results file untouched", observed, ok))
    return rows


@_probe("bad input", "numbers as people write them", cli=True)
def probe_numbers(ctx):
    family, name = "bad input", probe_numbers.probe_name
    folder = _folder(ctx, "numbers")
    text = ("particles: {kind: lattice, dim: 2, n: 1e1, spacing: 1E-3, jitter: .1}\n"
            "kernel: {h_over_dr: 2e0}\nsolve: {tol: 1e-9, density: {moments: 1E2}}\noutput: {plots: false}\n")
    case = _write(folder, "case.yaml", text=text)
    done = _cli([case, "--output", "r.h5", "--quiet"], folder)
    expected = "runs (exit 0): n 10, spacing 0.001, jitter 0.1, h/δr 2, tol 1e-9, moments 100 as numbers"
    if done.returncode != 0:
        return [_row(family, name, "n: 1e1, spacing: 1E-3, jitter: .1, h_over_dr: 2e0, tol: 1e-9, moments: 1E2", expected,
                     f"exit {done.returncode}: {_stderr_line(done)[1]}", False)]
    r = _read_h5(os.path.join(folder, "r.h5"))
    got = (r["n_particles"], r["spacing"], r["h_over_dr"], r["solver"]["lambda_min"]["tol"])
    return [_row(family, name, "n: 1e1, spacing: 1E-3, jitter: .1, h_over_dr: 2e0, tol: 1e-9, moments: 1E2", expected,
                 f"exit 0; N {got[0]}, spacing {got[1]:g}, h/δr {got[2]:g}, tol {got[3]:g}", got == (100, 1e-3, 2.0, 1e-9))]


#: (what is written, the key, words of what is allowed, the value as given)
REFUSALS = [
    ("particles: {kind: lattice, dim: 2, n: 10, jitter: -2e+3}", "particles.jitter", "[0.0, 0.5)", "-2000"),
    ("particles: {kind: lattice, dim: 2, n: 10}\nsolve: {tol: 1e-20}", "solve.tol", "[1e-15, 0.01]", "1e-20"),
    ("particles: {kind: lattice, dim: 2, n: 10}\nkernel: {h_over_dr: 1E3}", "kernel.h_over_dr", "(0, 20]", "1000"),
    ("particles: {kind: lattice, dim: 2, n: 2.5}", "particles.n", "integer", "2.5"),
    ("particles: {kind: lattice, dim: 2, n: 10, spacing: 0}", "particles.spacing", "> 0", "0"),
    ("particles: {kind: lattice, dim: 2, n: 10, spacing: .nan}", "particles.spacing", "> 0", "nan"),
    ("particles: {kind: lattice, dim: 2, n: 10, spacing: .inf}", "particles.spacing", "> 0", "inf"),
    ("particles: {kind: lattice, dim: two, n: 10}", "particles.dim", "[1, 3]", "two"),
    ("particles: {kind: lattice, dim: 2, n: 10}\nsolve: {tol: 1e-3x}", "solve.tol", "number", "1e-3x"),
    ("particles: {kind: file, path: POINTS, dim: 2, spacing: 1, box: [4, .nan]}", "particles.box", "positive", "nan"),
    ("particles: {kind: file, path: POINTS, dim: 2, spacing: 1, box: [4, .inf]}", "particles.box", "positive", "inf"),
]


@_probe("bad input", "refusals", cli=True)
def probe_refusals(ctx):
    family, name = "bad input", probe_refusals.probe_name
    rows = []
    for text, key, allowed, given in REFUSALS:
        folder = _folder(ctx, "refusal")
        inputs = {"case.yaml"}
        if "POINTS" in text:
            inputs.add(os.path.basename(_point_file(_LocalCtx(folder), _block(4))))
            text = text.replace("POINTS", sorted(inputs - {"case.yaml"})[0])
        case = _write(folder, "case.yaml", text=text + "\noutput: {plots: false}\n")
        done = _cli([case], folder)
        one, line = _stderr_line(done)
        named = all(w in line for w in (case, key, allowed, given))
        written = _files_written(folder, inputs)
        ok = done.returncode == 2 and one and named and not written
        rows.append(_row(family, name, text.replace("\n", "; "),
                         f"exit 2; one line naming the file, {key}, {allowed}, {given}; nothing written",
                         f"exit {done.returncode}; {line}" + (f"; wrote {written}" if written else ""), ok))
    return rows


@_probe("geometry", "non-finite coordinates in a file", cli=True)
def probe_nonfinite(ctx):
    family, name = "geometry", probe_nonfinite.probe_name
    rows = []
    for bad in (math.nan, math.inf, -math.inf):
        folder = _folder(ctx, "nonfinite")
        x = _block(4)
        x[5, 1] = bad
        points = _point_file(_LocalCtx(folder), x)
        case = _write(folder, "case.yaml", {"particles": {"kind": "file", "path": os.path.basename(points),
                                                          "dim": 2, "spacing": 1.0}, "output": {"plots": False}})
        done = _cli([case], folder)
        one, line = _stderr_line(done)
        written = _files_written(folder, {"case.yaml", os.path.basename(points)})
        ok = done.returncode == 2 and one and "particles.path" in line and case in line and not written
        rows.append(_row(family, name, f"a point with y = {bad}", "exit 2, one line naming the file and "
                         "particles.path, nothing written", f"exit {done.returncode}; {line}"
                         + (f"; wrote {written}" if written else ""), ok))
    return rows


class _LocalCtx:
    """A Context stand-in for rank-0-only code (command-line probes)."""

    def __init__(self, folder):
        self.folder, self._count = folder, itertools.count()

    def fresh(self, stem="case"):
        return os.path.join(self.folder, f"{stem}{next(self._count)}")

    def on_root(self, fn):
        return fn()


@_probe("graphs", "no neighbours at all: exit status", cli=True)
def probe_no_neighbours_cli(ctx):
    family, name = "graphs", probe_no_neighbours_cli.probe_name
    folder = _folder(ctx, "noneighbours")
    case = _write(folder, "case.yaml", _lattice(2, 6, h=0.4))
    done = _cli([case, "--output", "r.h5"], folder)
    one, line = _stderr_line(done)
    ok = done.returncode in (1, 2) and one and not os.path.exists(os.path.join(folder, "r.h5"))
    return [_row(family, name, "2-D 6×6, h/δr 0.4, CLI", "exit 1 or 2, one line, no results file",
                 f"exit {done.returncode}; {line}", ok)]


@_probe("geometry", "more ranks than particles", cli=True)
def probe_more_ranks(ctx):
    family, name = "geometry", probe_more_ranks.probe_name
    folder = _folder(ctx, "ranks")
    exact = _exact(1, 4, 1.5)
    kappa = exact[-1] / exact[1]
    case = _write(folder, "case.yaml", _lattice(1, 4, h=1.5))
    done = _cli([case, "--output", "r.h5", "--quiet"], folder, ranks=5)
    expected = f"κ = {kappa:.12g} (20), exit 0"
    if done.returncode != 0:
        return [_row(family, name, "1-D n = 4 (N = 4), h/δr 1.5, on 5 ranks", expected,
                     f"exit {done.returncode}: {_stderr_line(done)[1]}", False)]
    got = _read_h5(os.path.join(folder, "r.h5"))["condition_number"]
    return [_row(family, name, "1-D n = 4 (N = 4), h/δr 1.5, on 5 ranks", expected, f"κ = {got:.15g}",
                 _rel(got, kappa) <= 1e-10)]


@_probe("determinism", "1, 2 and 3 ranks", cli=True)
def probe_ranks(ctx):
    family, name = "determinism", probe_ranks.probe_name
    folder = _folder(ctx, "determinism")
    case = _write(folder, "case.yaml", _lattice(2, 16, jitter=0.3, seed=4, solve={"tol": 1e-11}))
    values, rows = {}, []
    for ranks in (1, 2, 3):
        done = _cli([case, "--output", f"r{ranks}.h5", "--quiet"], folder, ranks=ranks)
        if done.returncode != 0:
            return [_row(family, name, f"2-D 16×16 jitter 0.3 on {ranks} ranks", "exit 0",
                         f"exit {done.returncode}: {_stderr_line(done)[1]}", False)]
        r = _read_h5(os.path.join(folder, f"r{ranks}.h5"))
        values[ranks] = (r["condition_number"], r["particles"]["positions"])
    done = _cli([case, "--output", "again.h5", "--quiet"], folder)
    again = _read_h5(os.path.join(folder, "again.h5"))["condition_number"] if done.returncode == 0 else math.nan
    spread = max(_rel(values[k][0], values[1][0]) for k in (2, 3))
    same_pos = all(np.array_equal(values[k][1], values[1][1]) for k in (2, 3))
    rows.append(_row(family, name, "2-D 16×16 jitter 0.3, tol 1e-11, CLI on 1, 2, 3 ranks and again on 1",
                     "κ within 1e-10 across rank counts, identical positions, bit-identical on repeat",
                     f"κ = {values[1][0]!r}; spread {spread:.1e}; positions {'identical' if same_pos else 'DIFFER'}; "
                     f"repeat {'identical' if again == values[1][0] else f'DIFFERS ({again!r})'}",
                     spread <= 1e-10 and same_pos and again == values[1][0]))
    return rows


#: A case whose solves last long enough to be interrupted (tens of seconds), and a quick one
#: that writes the earlier results file the interruption must leave intact.
_SLOW = _lattice(2, 250, jitter=0.2, solve={"tol": 1e-12})
_QUICK = _lattice(2, 10)


def _interrupt(folder, sig, ranks=None):
    """Start the slow case, send ``sig`` once λ_min has started, return (process, seconds from
    the signal to the exit)."""
    case = os.path.join(folder, "slow.yaml")
    # A shell's background job (``nohup … &``, a CI runner's) starts with SIGINT ignored, and a
    # child inherits an ignored signal (caught ones are reset by exec): Python then installs no
    # KeyboardInterrupt handler and the run ignores the signal.  The child is started with
    # SIGINT caught here for the moment of the fork, as from a terminal.
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen(_command([case, "--output", "r.h5"], ranks), cwd=folder, env=_env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    for line in proc.stdout:
        if "lambda_min" in line:
            break
    time.sleep(0.3)
    t0 = time.perf_counter()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=300)
    return proc.returncode, time.perf_counter() - t0, out, err


@_probe("interruption", "SIGINT and SIGTERM mid-solve", cli=True)
def probe_interrupt(ctx):
    family, name = "interruption", probe_interrupt.probe_name
    folder = _folder(ctx, "interrupt")
    _write(folder, "slow.yaml", _SLOW)
    _write(folder, "quick.yaml", _QUICK)
    done = _cli(["quick.yaml", "--output", "r.h5", "--quiet"], folder)
    if done.returncode != 0:
        return [_row(family, name, "the earlier results file", "exit 0", f"exit {done.returncode}", False)]
    rows = []
    runs = [(signal.SIGINT, None), (signal.SIGTERM, None)]
    if not ctx.quick:
        runs += [(signal.SIGINT, 2), (signal.SIGTERM, 2)]
    for sig, ranks in runs:
        before = _snapshot(folder)
        code, latency, out, err = _interrupt(folder, sig, ranks)
        after = _snapshot(folder)
        untouched = after == before
        finished = "results written" in out
        ok = code != 0 and untouched and not finished
        rows.append(_row(family, name, f"2-D 400×400 jittered, tol 1e-12, {sig.name} {'under mpiexec -n ' + str(ranks) if ranks else 'serial'} "
                         "after λ_min started", "exit non-zero, no partial results file, the earlier one intact",
                         f"exit {code} {latency:.1f} s after the signal; earlier results "
                         f"{'intact' if untouched else 'CHANGED'}; files {sorted(after)}", ok))
    return rows


# ------------------------------------------------------------------------------------------
# running and reporting
# ------------------------------------------------------------------------------------------
def run_probes(comm, quick=True, cli=True, only=None, progress=None, sizes=None) -> list[Outcome]:
    """Run every probe (``only``: words a probe's name or family must contain); command-line
    probes on rank 0 when ``cli``.  Returns the rows (the same on every rank)."""
    ctx = Context(comm, quick, sizes=sizes)
    rows: list[Outcome] = []
    try:
        for spec in PROBES:
            if only and not any(w.lower() in (spec.name + " " + spec.family).lower() for w in only):
                continue
            if spec.cli and not cli:
                continue
            t0 = time.perf_counter()
            if spec.cli:
                got = ctx.on_root(lambda: _safely(spec, ctx))
            else:
                got = _safely(spec, ctx)
            dt = comm.allreduce(time.perf_counter() - t0, op=_max_op())
            for row in got:
                row.seconds = round(dt, 2)
                if row.status != PASS:
                    row.known = known_defect(spec.name, row.case)
            rows += got
            if progress and comm.rank == 0:
                progress(spec, got, dt)
    finally:
        ctx.close()
    return rows


def _max_op():
    from mpi4py import MPI

    return MPI.MAX


def _safely(spec, ctx) -> list[Outcome]:
    try:
        return spec.fn(ctx)
    except Exception as exc:  # noqa: BLE001 - a probe that crashes is a failed row
        return [Outcome(spec.family, spec.name, "(the probe itself)", "runs", f"{type(exc).__name__}: {_one_line(exc)}", FAIL)]


def markdown(rows: list[Outcome]) -> str:
    head = "| family | probe | case | expected | observed | result | s |\n| --- | --- | --- | --- | --- | --- | --- |\n"

    def cell(text):
        return str(text).replace("|", "\\|").replace("\n", " ")

    body = "".join(
        f"| {cell(r.family)} | {cell(r.probe)} | {cell(r.case)} | {cell(r.expected)} | {cell(r.observed)} | "
        f"{r.status}{' (known)' if r.known else ''} | {r.seconds:g} |\n" for r in rows
    )
    return head + body


def summary(rows: list[Outcome]) -> dict:
    count = {s: sum(r.status == s for r in rows) for s in (PASS, FAIL, NOT_YET)}
    count["known"] = sum(bool(r.known) for r in rows)
    count["unexpected"] = sum(r.status != PASS and not r.known for r in rows)
    return count


def write_tables(rows: list[Outcome], folder: str, meta: dict) -> tuple[str, str]:
    os.makedirs(folder, exist_ok=True)
    md, js = os.path.join(folder, "stress.md"), os.path.join(folder, "stress.json")
    s = summary(rows)
    with open(md, "w") as fh:
        fh.write(f"# Stress suite ({'quick' if meta.get('quick') else 'heavy'}, {meta.get('ranks')} rank(s), "
                 f"{meta.get('date')})\n\n{s[PASS]} pass, {s[FAIL]} FAIL, {s[NOT_YET]} not yet "
                 f"({s['known']} known defects)\n\n")
        fh.write(markdown(rows))
        known = {r.probe: r.known for r in rows if r.known}
        if known:
            fh.write("\nKnown defects:\n\n" + "".join(f"- {k}: {v}\n" for k, v in known.items()))
    with open(js, "w") as fh:
        json.dump({"meta": meta, "summary": s, "rows": [asdict(r) for r in rows]}, fh, indent=1, ensure_ascii=False)
    return md, js


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m sph_slepc stress", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the fast sizes only (well under 2 minutes)")
    ap.add_argument("--output", default=os.path.join("results", "stress"), help="folder of stress.md and stress.json")
    ap.add_argument("--only", default="", help="comma-separated words: run the probes whose name or family has one")
    args, status = parse_subcommand(ap, argv)
    if args is None:
        return status
    from mpi4py import MPI

    comm = MPI.COMM_WORLD

    only = [w.strip() for w in args.only.split(",") if w.strip()]
    return run_and_report(comm, args.quick, args.output, only)


def progress(spec, got, dt):
    """Print one line per probe (rank 0)."""
    s = summary(got)
    print(f"  {spec.family:15s} {spec.name:52s} {s[PASS]} pass, {s[FAIL]} FAIL, {s[NOT_YET]} not yet "
          f"({dt:.1f} s)", flush=True)


def run_and_report(comm, quick, output, only=None, sizes=None, table=False) -> int:
    """Run the probes, write the tables to ``output``, print the rows that did not pass (the
    whole table with ``table``); 1 if a failure is not a known defect, else 0."""
    t0 = time.perf_counter()
    rows = run_probes(comm, quick=quick, cli=True, only=only, progress=progress, sizes=sizes)
    s = summary(rows)
    if comm.rank == 0:
        from .. import __version__

        meta = {"quick": quick, "ranks": comm.size, "sizes": sizes or {}, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "seconds": round(time.perf_counter() - t0, 1), "sph_slepc_version": __version__}
        md, js = write_tables(rows, output, meta)
        if table:
            print(markdown(rows), flush=True)
        for r in rows:
            if r.status != PASS:
                print(f"{r.status}{' (known)' if r.known else ''}: {r.probe}: {r.case}: {r.observed}", flush=True)
        print(f"stress: {s[PASS]} pass, {s[FAIL]} FAIL, {s[NOT_YET]} not yet ({s['known']} known defects, "
              f"{s['unexpected']} unexpected) in {meta['seconds']} s; tables {md}, {js}", flush=True)
    return 1 if s["unexpected"] else 0
