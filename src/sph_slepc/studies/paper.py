"""The paper's study: ``python -m sph_slepc paper [--cases DIR] [--output DIR] [--quick]``.

Runs every set of the paper's §4 (the case files of ``cases/paper/``), writes each one's results
file, plots and report, the overlays of its Figs. 8–11 (``output/compare.py``), and
``paper-study.md``: each statement of §4.2, §4.3 and the conclusion beside what this tool
measures, with the criterion that decides "agrees".  The criteria read the paper's words
("barely", "slightly", "small") as stated in each row; the numbers are there for the reader to
judge otherwise.  The paper's own ISPH snapshots (a lid-driven cavity, a Taylor–Green run) are
not distributed; real runs of PySPH stand for them (``REAL_SETS``: its SISPH Taylor–Green run
and its cavity, committed in ``cases/data/series/``), and decide the verdicts; the sets that stood
in before (``STAND_INS``: jittered, shifted, and the lattice carried by the exact Taylor–Green
map) are kept as extra rows, labelled.  A case whose ``particles.path`` names a sequence is run as
a series (the dam break: the conclusion's moving free surface).

``--quick`` shrinks every set (for the tests): its numbers are not the paper's.  The runs are
collective over the communicator; files are written by rank 0.
"""
from __future__ import annotations

import argparse
import glob
import os
import time
from dataclasses import dataclass

import numpy as np
import yaml

from ..arguments import parse_subcommand

PROG = "python -m sph_slepc paper"

#: The overlays: (file stem, title, sets), as the paper's Figs. 8–11.
FIGURES = [
    ("fig8-periodic-disorder", "Fig. 8: periodic 39 × 39, Cartesian and disordered (PySPH's cavity, jittered, shifted)",
     ["cartesian-2d-n39", "cavity-tvf-2d-n39", "disordered-2d-n39", "shifted-2d-n39"]),
    ("fig9-taylor-green", "Fig. 9: periodic 101 × 101, Cartesian and Taylor–Green (PySPH's SISPH run, and the exact map)",
     ["cartesian-2d-n101", "taylor-green-sisph-2d-n101", "taylor-green-sisph-own-volumes-2d-n101",
      "taylor-green-2d-n101"]),
    ("fig10-free-surface", "Fig. 10: 39 × 39 Cartesian, periodic and free surface",
     ["cartesian-2d-n39", "free-surface-2d-n39", "free-surface-dirichlet-2d-n39"]),
    ("fig11-free-surface-disordered", "Fig. 11: 39 × 39 disordered, periodic and free surface",
     ["disordered-2d-n39", "free-surface-disordered-2d-n39", "free-surface-disordered-dirichlet-2d-n39"]),
    ("walls", "Walls (the paper's open question): 39 × 39, periodic, free surface, mirror walls, a tank",
     ["cartesian-2d-n39", "free-surface-2d-n39", "walls-mirror-2d-n39", "tank-mirror-2d-n39"]),
]
#: Sizes of ``--quick`` (n of each kind of set).
QUICK_N = {"lattice": 12, "taylor-green": 12, "shifted": 12}
#: "Barely", "slightly": within this relative change.
BARELY = 0.10
#: "A small peak": at most this fraction of the eigenvalues beyond the Cartesian λ_max.
SMALL_FRACTION = 0.05
#: Eigenvalues within this fraction of the largest are one distinct value.
DISTINCT_RTOL = 1e-8
#: The conclusion's lattices: (d, n values) for the fitted exponent of κ (exact, Eq. (20)).
SCALING_SIZES = {1: (40, 80, 160), 2: (40, 80, 160), 3: (20, 40, 80)}
SCALING_SIZES_QUICK = {1: (10, 20), 2: (10, 20), 3: (6, 12)}
SCALING_KERNELS = ("wendland-c2", "wendland-c4", "cubic-spline", "quintic-spline", "gaussian")
EXPONENT_TOLERANCE = 0.05


@dataclass
class Finding:
    section: str
    paper: str  # what the paper writes (paraphrased)
    measured: str  # what this tool measured
    criterion: str  # how "agrees" is decided
    verdict: str  # agrees | partly | does not agree | not measured


def _verdict(oks: list[bool]) -> str:
    if not oks:
        return "not measured"
    return "agrees" if all(oks) else ("does not agree" if not any(oks) else "partly")


# -- running the sets ------------------------------------------------------------------------
def case_paths(folder: str) -> list[str]:
    return sorted(glob.glob(os.path.join(folder, "*.yaml")))


def _quick_case(path: str, folder: str, comm) -> str:
    """A copy of the case file with its set shrunk to QUICK_N (the rest as it is), written by
    rank 0 for every rank."""
    out = os.path.join(folder, os.path.basename(path))
    if comm.rank == 0:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
        p = data["particles"]
        if p["kind"] in QUICK_N:
            p["n"] = min(p["n"], QUICK_N[p["kind"]])
        if p["kind"] == "file" and not os.path.isabs(p["path"]):  # the copy lives elsewhere: its file as it was
            p["path"] = os.path.join(os.path.dirname(os.path.abspath(path)), p["path"])
        os.makedirs(folder, exist_ok=True)
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(f"# --quick copy of {os.path.basename(path)}: n <= {QUICK_N}\n" + yaml.safe_dump(data, sort_keys=False))
    comm.Barrier()
    return out


def run_sets(paths: list[str], output: str, comm, quick: bool = False, log=print) -> dict:
    """Run each case into ``output/NAME.h5`` (+ plots and report); {name: results dict}."""
    from ..config import check_particles, load_case
    from ..pipeline import run_case
    from ..output.plots import write_plots
    from ..output.report import write_report
    from ..output.results import read_results, write_results

    runs = {}
    for path in paths:
        source = _quick_case(path, os.path.join(output, "quick-cases"), comm) if quick else path
        name = os.path.splitext(os.path.basename(path))[0]
        if _is_series(path):
            runs.update(_run_series(source, name, output, comm, log))
            continue
        case = load_case(source, os.path.join(output, f"{name}.h5"))
        check_particles(case)
        t0 = time.perf_counter()
        results = run_case(case, comm, quiet=True)
        if comm.rank == 0:
            write_results(results, case.output.file)
            figures = write_plots(case.output.file) if case.output.plots else []
            write_report(case.output.file, figures)
            runs[case.name] = read_results(case.output.file)
            log(f"  {case.name}: N = {results.n_particles}, κ = {results.condition_number:.6g} "
                f"({time.perf_counter() - t0:.1f} s)")
        comm.Barrier()
    return runs


def _is_series(path: str) -> bool:
    """Whether the case's ``particles.path`` names a sequence of snapshots (``particles.is_sequence``)."""
    from ..particles import is_sequence

    with open(path, encoding="utf-8") as fh:
        p = (yaml.safe_load(fh) or {}).get("particles", {})
    if p.get("kind") != "file":
        return False
    where = p["path"] if os.path.isabs(p["path"]) else os.path.join(os.path.dirname(os.path.abspath(path)), p["path"])
    return is_sequence(where)


def _run_series(path: str, name: str, output: str, comm, log) -> dict:
    """The series of ``path`` (``studies/series.py``) into ``output/NAME.h5`` with its plots and
    report; {name: {"series": the rows, ...}} on rank 0."""
    from ..output.series import read_series
    from . import series

    out = os.path.join(output, f"{name}.h5")
    t0 = time.perf_counter()
    status = series.run_series(series.parse_args([path, "--output", out, "--quiet"]), comm)
    if status != 0:
        raise RuntimeError(f"{path}: the series stopped with exit status {status}")
    if comm.rank != 0:
        return {}
    s = read_series(out)
    log(f"  {name}: a series of {len(s.rows)} snapshots, κ from {min(r['condition_number'] for r in s.rows):.6g} to "
        f"{max(r['condition_number'] for r in s.rows):.6g} ({time.perf_counter() - t0:.1f} s)")
    return {name: {"series": s.rows, "case_name": name}}


# -- the statements --------------------------------------------------------------------------
def _ratio(runs, a, b, key="condition_number"):
    return float(runs[a][key]) / float(runs[b][key])


def _have(runs, *names) -> bool:
    return all(n in runs for n in names)


def _scale(run) -> float:
    """δr² of a run: its eigenvalues times this are those of spacing 1, comparable between sets."""
    return float(run.get("spacing", 1.0)) ** 2


def _spectrum(run) -> np.ndarray | None:
    """The full spectrum, ascending, as δr²λ."""
    ev = run.get("spectrum", {}).get("eigenvalues")
    return None if ev is None else np.sort(np.asarray(ev)) * _scale(run)


def _distinct_count(ev: np.ndarray) -> tuple[int, float]:
    """Distinct non-zero values and the fraction of the non-zero eigenvalues in multiplets."""
    from ..output.report import distinct_nonzero

    _, sizes = distinct_nonzero(ev)
    return len(sizes), float(sizes[sizes > 1].sum() / sizes.sum())


#: The real ISPH sets of §4.2 and the lattices they are compared with: (set, lattice, what it is).
REAL_SETS = [("taylor-green-sisph-2d-n101", "cartesian-2d-n101", "PySPH SISPH Taylor–Green, t = 0.5, V = δr²"),
             ("taylor-green-sisph-own-volumes-2d-n101", "cartesian-2d-n101",
              "the same run, its own volumes m/ρ"),
             ("cavity-tvf-2d-n39", "cartesian-2d-n39", "PySPH TVF cavity, steady (t = 10), periodic")]
#: The sets that stood in for the paper's snapshots before real runs: (set, lattice, what it is).
STAND_INS = [("disordered-2d-n39", "cartesian-2d-n39", "stand-in: jittered lattice"),
             ("shifted-2d-n39", "cartesian-2d-n39", "stand-in: shifted lattice"),
             ("taylor-green-2d-n101", "cartesian-2d-n101", "stand-in: exact Taylor–Green map, no shifting")]


def _against(runs, pairs, judge) -> tuple[list[str], list[bool]]:
    """For each (set, lattice, label) run: the text and ``judge(ratio)``."""
    parts, oks = [], []
    for d, c, label in pairs:
        if not _have(runs, d, c):
            continue
        r = _ratio(runs, d, c)
        oks.append(judge(r))
        parts.append(f"{d} ({label}): κ = {runs[d]['condition_number']:.6g} against {runs[c]['condition_number']:.6g} "
                     f"({c}), {100 * (r - 1):+.1f} %")
    return parts, oks


def _real_first(real: tuple, stand_in: tuple) -> tuple[str, list[bool]]:
    """The measured text (real sets, then the stand-ins labelled) and the oks that decide: the
    real sets' where any ran, else the stand-ins'."""
    (real_parts, real_oks), (stand_parts, stand_oks) = real, stand_in
    text = "; ".join(real_parts)
    if stand_parts:
        text += ("; " if text else "") + "stand-ins, not ISPH output (not judged" + (")" if real_oks else
                                                                                   ": no real set run)") + ": " \
            + "; ".join(stand_parts)
    return text, real_oks if real_oks else stand_oks


def disorder_and_kappa(runs) -> Finding:
    judge = lambda r: abs(r - 1) <= BARELY  # noqa: E731
    text, oks = _real_first(_against(runs, REAL_SETS, judge), _against(runs, STAND_INS, judge))
    return Finding("§4.2", "Particle disorder barely changes the condition number.", text,
                   f"every |κ_disordered/κ_Cartesian − 1| ≤ {BARELY:.0%} on the real ISPH sets (with the paper's "
                   "volume δr² and with the run's own m/ρ: the verdict depends on the operator a code solves)",
                   _verdict(oks))


def top_peak(runs) -> Finding:
    cart = _spectrum(runs.get("cartesian-2d-n39", {})) if "cartesian-2d-n39" in runs else None
    real, stand = ([], []), ([], [])
    for d, label in (("cavity-tvf-2d-n39", "PySPH cavity"), ("disordered-2d-n39", "stand-in: jittered"),
                     ("shifted-2d-n39", "stand-in: shifted")):
        ev = _spectrum(runs[d]) if d in runs else None
        if ev is None or cart is None:
            continue
        top = cart[-1]
        above = float(np.mean(ev > top))
        into = real if label.startswith("PySPH") else stand
        into[1].append(0.0 < above <= SMALL_FRACTION)
        into[0].append(f"{d} ({label}): {100 * above:.2f} % of the eigenvalues above the Cartesian δr²λ_max = {top:.6g}, "
                       f"up to {ev[-1]:.6g} ({100 * (ev[-1] / top - 1):+.2f} %)")
    text, oks = _real_first(real, stand)
    return Finding("§4.2", "Disorder makes a small peak at the top of the spectrum.", text or "no full spectra",
                   f"some, and at most {SMALL_FRACTION:.0%}, of the eigenvalues beyond the Cartesian λ_max", _verdict(oks))


#: The plateau's level: the eigenvalue below which this fraction of the spectrum lies.
PLATEAU_QUANTILE = 0.75


def _quantile(run, q: float) -> float | None:
    """The q-quantile of the spectrum as δr²λ: from the full spectrum, or the KPM density's integral."""
    ev = _spectrum(run)
    if ev is not None:
        return float(np.quantile(ev, q))
    density = run.get("spectrum", {}).get("density")
    if density is None or "x" not in density:
        return None
    x, rho = np.asarray(density["x"]), np.clip(np.asarray(density["density"]), 0.0, None)
    cdf = np.r_[0.0, np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(x))]
    return float(np.interp(q, cdf / cdf[-1], x)) * _scale(run)


def _exact_quantile(run, q: float) -> float | None:
    """The q-quantile of the exact spectrum (20) of a perfect lattice's results (the check on KPM)."""
    t = run.get("theory", {})
    if "condition_number_exact" not in t or t.get("packing") != "cubic":
        return None
    from .. import theory
    from ..kernels import make_kernel
    from ..particles import Lattice

    kernel = make_kernel(str(run["kernel"]), int(run["dim"]), float(run["h_over_dr"]), float(run["spacing"]))
    return float(np.quantile(theory.exact_spectrum(kernel, Lattice(dim=int(run["dim"]), n=int(t["n"]),
                                                                  spacing=float(run["spacing"]))), q)) * _scale(run)


def taylor_green_plateau(runs) -> Finding:
    statement = "The Taylor–Green set lowers the plateau slightly."
    q = PLATEAU_QUANTILE
    cart = _quantile(runs["cartesian-2d-n101"], q) if "cartesian-2d-n101" in runs else None
    if cart is None:
        return Finding("§4.2", statement, "no Cartesian 101 × 101 spectrum or density", "", "not measured")
    exact = _exact_quantile(runs["cartesian-2d-n101"], q)
    check = "" if exact is None else f" (exact (20): {exact:.4g}, so the spectra resolve it to {abs(cart - exact):.1g})"
    real, stand = ([], []), ([], [])
    for name, label in (("taylor-green-sisph-2d-n101", "PySPH SISPH, V = δr²"),
                        ("taylor-green-sisph-own-volumes-2d-n101", "PySPH SISPH, m/ρ"),
                        ("taylor-green-2d-n101", "stand-in: exact map")):
        tg = _quantile(runs[name], q) if name in runs else None
        if tg is None:
            continue
        into = stand if label.startswith("stand-in") else real
        into[1].append(1.0 - BARELY <= tg / cart < 1.0)
        into[0].append(f"{name} ({label}): δr²λ = {tg:.4g}, {100 * (tg / cart - 1):+.1f} %")
    if not (real[0] or stand[0]):
        return Finding("§4.2", statement, "no Taylor–Green spectrum or density", "", "not measured")
    text, oks = _real_first(real, stand)
    return Finding("§4.2", statement,
                   f"{q:.0%} of the eigenvalues lie below δr²λ = {cart:.4g} on the Cartesian lattice{check}; " + text,
                   f"the plateau's level (the {q:.0%} quantile of the spectrum) lower, by at most {BARELY:.0%}",
                   _verdict(oks))


def free_surface_steps(runs) -> Finding:
    if not _have(runs, "cartesian-2d-n39", "free-surface-2d-n39"):
        return Finding("§4.3", "", "not run", "", "not measured")
    per, free = _spectrum(runs["cartesian-2d-n39"]), _spectrum(runs["free-surface-2d-n39"])
    if per is None or free is None:
        return Finding("§4.3", "", "no full spectra", "", "not measured")
    (n_per, m_per), (n_free, m_free) = _distinct_count(per), _distinct_count(free)
    return Finding("§4.3", "Without periodicity the Cartesian spectrum becomes a continuous curve with steps.",
                   f"distinct non-zero eigenvalues: {n_free} of {len(free) - 1} (free surface) against {n_per} (periodic); "
                   f"in multiplets (the steps): {100 * m_free:.0f} % against {100 * m_per:.0f} %",
                   "at least twice as many distinct values as periodic, and some multiplets left",
                   _verdict([n_free >= 2 * n_per and m_free > 0.0]))


def intermediate_drop(runs) -> Finding:
    parts, oks = [], []
    for per_name, free_name in (("cartesian-2d-n39", "free-surface-2d-n39"), ("disordered-2d-n39", "free-surface-disordered-2d-n39")):
        if not _have(runs, per_name, free_name):
            continue
        per, free = _spectrum(runs[per_name]), _spectrum(runs[free_name])
        if per is None or free is None or len(per) != len(free):
            continue
        middle = slice(len(per) // 4, 3 * len(per) // 4)
        ratio = float(np.median(free[middle] / per[middle]))
        oks.append(ratio < 1.0)
        parts.append(f"{free_name} against {per_name}: median λ_free/λ_periodic over the middle half of the "
                     f"sorted spectrum {ratio:.4f}")
    return Finding("§4.3", "Without periodicity the intermediate eigenvalues drop.", "; ".join(parts) or "no full spectra",
                   "the median ratio, index by index over the middle half, below 1", _verdict(oks))


def free_surface_extremes(runs) -> Finding:
    parts, oks = [], []
    for per_name, free_name in (("cartesian-2d-n39", "free-surface-2d-n39"), ("cartesian-2d-n39", "free-surface-dirichlet-2d-n39"),
                                ("disordered-2d-n39", "free-surface-disordered-2d-n39"),
                                ("disordered-2d-n39", "free-surface-disordered-dirichlet-2d-n39")):
        if not _have(runs, per_name, free_name):
            continue
        lo, hi, k = (_ratio(runs, free_name, per_name, key) for key in ("lambda_min", "lambda_max", "condition_number"))
        oks.append(all(abs(r - 1) <= BARELY for r in (lo, hi, k)))
        condition = runs[free_name].get("free_surface", "neumann")
        parts.append(f"{free_name} ({condition}) against {per_name}: λ_min × {lo:.3f}, λ_max × {hi:.4f}, κ = "
                     f"{runs[free_name]['condition_number']:.5g} against {runs[per_name]['condition_number']:.5g} (× {k:.3f})")
    return Finding("§4.3", "Without periodicity the extreme eigenvalues barely move: the conditioning is almost unchanged.",
                   "; ".join(parts) or "not run", f"λ_min, λ_max and κ each within {BARELY:.0%}", _verdict(oks))


#: The wall sets against others: (walled, other, what the pair tells: "free" walls against the
#: paper's free surface of the same set, "model" one wall model against another, "periodic" or
#: "tank": the expected factors, shown, not judged).
WALL_PAIRS = [("walls-mirror-2d-n39", "cartesian-2d-n39", "periodic"),
              ("walls-mirror-2d-n39", "free-surface-2d-n39", "free"),
              ("walls-mirror-disordered-2d-n39", "disordered-2d-n39", "periodic"),
              ("walls-mirror-disordered-2d-n39", "free-surface-disordered-2d-n39", "free"),
              ("walls-extrapolated-2d-n39", "walls-mirror-2d-n39", "model"),
              ("walls-unknowns-2d-n39", "walls-mirror-2d-n39", "model"),
              ("tank-mirror-2d-n39", "walls-mirror-2d-n39", "tank"),
              ("tank-extrapolated-2d-n39", "tank-mirror-2d-n39", "model"),
              ("tank-unknowns-2d-n39", "tank-mirror-2d-n39", "model")]


def walls(runs) -> Finding:
    """The paper's open question: do walls change κ significantly?  κ of the box closed by walls
    against the paper's free surface of the same set and between wall models (judged: within
    ``BARELY`` is not significant), and against the periodic box and a tank (shown)."""
    parts, oks = [], []
    for walled, other, kind in WALL_PAIRS:
        if not _have(runs, walled, other):
            continue
        k = _ratio(runs, walled, other)
        parts.append(f"{walled} against {other}: κ = {runs[walled]['condition_number']:.5g} against "
                     f"{runs[other]['condition_number']:.5g} (× {k:.3f})")
        if kind in ("free", "model"):
            oks.append(abs(k - 1) <= BARELY)
    if not parts:
        return Finding("§5 (open)", "", "no wall sets run", "", "not measured")
    verdict = {"agrees": "answered: not significant", "does not agree": "answered: significant",
               "partly": "answered: partly significant", "not measured": "not measured"}[_verdict(oks)]
    return Finding("§5 (open)", "It is hard to guess whether walls will modify the conditioning of the discrete "
                   "Poisson equation in a significant way.", "; ".join(parts),
                   f"κ with walls against the free surface of the same set, and between wall models, within "
                   f"{BARELY:.0%}: not significant (against the periodic box, and for a tank with p = 0 on top, the "
                   "factors are shown, not judged)", verdict)


#: The conclusion's moving free surface: the series that answers it.
MOVING_SURFACE = "dam-break-sisph-2d"


def moving_free_surface(runs) -> Finding:
    """The conclusion's open point, realistic flows with a moving free surface: κ(t) along a real
    run (every snapshot certified), judged: a change beyond ``BARELY`` along the run is significant."""
    statement = "Realistic flows with a moving free surface are left to future work."
    run = runs.get(MOVING_SURFACE)
    if run is None or not run.get("series"):
        return Finding("conclusion (open)", statement, "no moving-free-surface series run", "", "not measured")
    rows = run["series"]
    kappa = np.array([r["condition_number"] for r in rows])
    surface = np.array([r["n_surface"] for r in rows])
    hi, lo = rows[int(np.argmax(kappa))], rows[int(np.argmin(kappa))]
    measured = (f"{MOVING_SURFACE} (PySPH SISPH dam break, p = 0 on the surface found per snapshot, extrapolated "
                f"walls), {len(rows)} snapshots t = {rows[0]['time']:g}…{rows[-1]['time']:g} s: κ from "
                f"{lo['condition_number']:.5g} (t = {lo['time']:g}) to {hi['condition_number']:.5g} "
                f"(t = {hi['time']:g}), × {kappa.max() / kappa.min():.2f}; κ(t = 0) = {kappa[0]:.5g}; surface "
                f"particles {surface.min()}…{surface.max()}; largest relative error estimate "
                f"{max(r['condition_number_error_estimate'] for r in rows):.1e}")
    significant = kappa.max() / kappa.min() - 1.0 > BARELY
    return Finding("conclusion (open)", statement, measured,
                   f"κ along the run changes by more than {BARELY:.0%}: the surface's motion matters",
                   "answered: significant" if significant else "answered: not significant")


def kappa_scaling(quick: bool = False) -> Finding:
    """Fitted exponent p of κ ∝ n^p from the exact spectrum (20) of periodic lattices."""
    from .. import theory
    from ..kernels import make_kernel
    from ..particles import Lattice

    sizes = SCALING_SIZES_QUICK if quick else SCALING_SIZES
    exponents, over_eq36, kappa = {}, {}, {}
    for dim, ns in sizes.items():
        for name in SCALING_KERNELS:
            kernel = make_kernel(name, dim, 2.0, 1.0)
            kappas = []
            for n in ns[-2:]:
                lam = theory.exact_spectrum(kernel, Lattice(dim=dim, n=n))
                kappas.append(lam.max() / lam[lam > DISTINCT_RTOL * lam.max()].min())
            exponents[(dim, name)] = float(np.log(kappas[1] / kappas[0]) / np.log(ns[-1] / ns[-2]))
            over_eq36[(dim, name)] = kappas[1] / theory.condition_number_eq36(kernel, ns[-1])
            kappa[(dim, name)] = kappas[1]
    lo, hi = min(exponents.values()), max(exponents.values())
    ok = all(abs(p - 2.0) <= EXPONENT_TOLERANCE for p in exponents.values())
    spread = max(max(kappa[(d, k)] for k in SCALING_KERNELS) / min(kappa[(d, k)] for k in SCALING_KERNELS) for d in sizes)
    measured = (f"exact κ (20), h/δr = 2, {len(SCALING_KERNELS)} kernels × d = 1, 2, 3, n = "
                + ", ".join(f"{ns[-2]}→{ns[-1]} ({d}-D)" for d, ns in sizes.items())
                + f": fitted exponent {lo:.4f} to {hi:.4f}; κ over Eq. (36) F∞ (nδr/2πσ)² at the largest n "
                f"{min(over_eq36.values()):.4f} to {max(over_eq36.values()):.4f}. The prefactor F∞ (δr/2πσ)² "
                f"depends on the kernel: at one n and d, κ differs by up to × {spread:.2f} between the kernels")
    return Finding("conclusion", "κ grows as the square of the number of particles per unit length, whatever the "
                   "dimension and the kernel.", measured, f"every exponent within 2 ± {EXPONENT_TOLERANCE}", _verdict([ok]))


def findings(runs: dict, quick: bool = False) -> list[Finding]:
    return [disorder_and_kappa(runs), top_peak(runs), taylor_green_plateau(runs), free_surface_steps(runs),
            intermediate_drop(runs), free_surface_extremes(runs), walls(runs), moving_free_surface(runs),
            kappa_scaling(quick)]


# -- the document ------------------------------------------------------------------------------
def sets_table(runs: dict) -> list[str]:
    rows = ["| set | N | boundaries | λ_min δr² | λ_max δr² | κ | κ exact (20) | (36) | (48) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    labels = {d: label for d, _, label in REAL_SETS + STAND_INS}
    for name, r in runs.items():
        if "series" in r:
            continue  # its own row in the statements, and its report
        s2 = float(r.get("spacing", 1.0)) ** 2
        t = r.get("theory", {})
        bound = "periodic" if r.get("periodic") else f"free surface ({r.get('free_surface', 'neumann')})"
        if r.get("walls"):
            bound = r["walls"] + ("" if r.get("free_surface", "neumann") == "neumann" and "y+" in r["walls"]
                                  else f", free surface ({r.get('free_surface', 'neumann')})")

        def g(key, scale=1.0, digits=8):
            v = t.get(key, r.get(key))
            return "—" if v is None or not np.isfinite(float(v)) else f"{float(v) * scale:.{digits}g}"

        shown = f"[{name}]({name}.md)" + (f" ({labels[name]})" if name in labels else "")
        rows.append(f"| {shown} | {r['n_particles']} | {bound} | {float(r['lambda_min']) * s2:.8g} | "
                    f"{float(r['lambda_max']) * s2:.8g} | {float(r['condition_number']):.8g} | {g('condition_number_exact')} | "
                    f"{g('condition_number_eq36', digits=6)} | {g('condition_number_eq48', digits=6)} |")
    return rows


def walls_section(runs: dict) -> list[str]:
    """The walls beside the periodic box and the free surface: λ_min, λ_max, κ (κ₂ and the
    asymmetry for a non-symmetric operator), the theory's value, and the factors explained."""
    names = ["cartesian-2d-n39", "free-surface-2d-n39", "walls-mirror-2d-n39", "walls-extrapolated-2d-n39",
             "walls-unknowns-2d-n39", "tank-mirror-2d-n39", "tank-extrapolated-2d-n39", "tank-unknowns-2d-n39",
             "disordered-2d-n39", "free-surface-disordered-2d-n39", "walls-mirror-disordered-2d-n39"]
    have = [n for n in names if n in runs]
    if not any(n.startswith(("walls-", "tank-")) for n in have):
        return []
    rows = ["| set | boundaries | λ_min δr² | λ_max δr² | κ | κ₂ | asymmetry | theory κ |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name in have:
        r, t = runs[name], runs[name].get("theory", {})
        s2 = float(r.get("spacing", 1.0)) ** 2
        theory = next((t[k] for k in ("condition_number_exact", "condition_number_box", "condition_number_free_surface")
                       if k in t), None)
        where = "periodic" if r.get("periodic") else (r.get("walls") or "free surface") + (
            ", p = 0 on the free surface" if r.get("free_surface") == "dirichlet" else "")
        rows.append(f"| {name} | {where} | {abs(complex(r['lambda_min'])) * s2:.8g} | {abs(complex(r['lambda_max'])) * s2:.8g} | "
                    f"{float(r['condition_number']):.8g} | {_or_dash(r.get('condition_number_2'))} | "
                    f"{_or_dash(r.get('asymmetry'), 3)} | {_or_dash(theory)} |")
    text = ["## Walls", "",
            "The paper's open question, on the 39 × 39 set (walls half a spacing beyond the outer particles; "
            "theory κ: exact for the box closed by mirror walls, else Eq. (27) with the box's lowest mode and "
            "λ_max of Eq. (35)).", ""] + rows + [""]
    k = {n: float(runs[n]["condition_number"]) for n in have}
    if "walls-mirror-2d-n39" in k and "cartesian-2d-n39" in k:
        text.append(f"Walls make the lowest mode a half wave, cos(πx/L) (K = π/L) against the periodic box's 2π/L: "
                    f"λ_min ≈ F2(σK)/σ² ≈ K² falls about four times and λ_max hardly moves, so κ grows "
                    f"× {k['walls-mirror-2d-n39'] / k['cartesian-2d-n39']:.3f}. The box closed by mirror walls is "
                    "exactly the periodic lattice of side 2L restricted to its cosine modes (docs/theory.md, "
                    "\"Mirror walls\"), so its κ has a closed form.")
    if "free-surface-2d-n39" in k and "walls-mirror-2d-n39" in k:
        text.append(f"The paper's free surface has the same half wave (its edge particles just miss neighbours: "
                    f"p' ≈ 0), and walls change κ by × {k['walls-mirror-2d-n39'] / k['free-surface-2d-n39']:.3f} "
                    "against it: the boundary condition, not the wall's discretisation, sets κ.")
    if "walls-extrapolated-2d-n39" in k and "walls-mirror-2d-n39" in k:
        text.append(f"The wall model hardly matters: extrapolated walls (Adami et al. 2012, a non-symmetric "
                    f"operator) give × {k['walls-extrapolated-2d-n39'] / k['walls-mirror-2d-n39']:.3f} of the mirror "
                    f"walls' κ, with asymmetry {float(runs['walls-extrapolated-2d-n39'].get('asymmetry', np.nan)):.2g} "
                    "and κ₂ within a fraction of a per cent of κ_eig.")
    unknowns = "walls-unknowns-2d-n39" in k and "walls-mirror-2d-n39" in k
    if unknowns:
        r = runs["walls-unknowns-2d-n39"]
        n_fluid, n_all = int(r.get("n_fluid", 0)), int(r["n_particles"])
        grown = n_all / n_fluid if n_fluid else float("nan")  # ((n + 2K)/n)^d of a closed box
        text.append(f"Wall particles as unknowns (Shao & Lo 2003) do change κ: their K layers a wall are part of "
                    f"the system ({n_fluid} fluid and {n_all - n_fluid} wall particles), which on this perfect "
                    f"lattice is the free-surface lattice of side n + 2K, so the half wave is that much longer: κ × "
                    f"{k['walls-unknowns-2d-n39'] / k['walls-mirror-2d-n39']:.3f} of the mirror walls', against "
                    f"((n + 2K)/n)² = {grown:.3f}; the factor tends to 1 as n grows, like (1 + 2K/n)².")
    if "tank-mirror-2d-n39" in k and "walls-mirror-2d-n39" in k:
        text.append(f"A tank, p = 0 on its free surface at the top, has a quarter wave (K = π/(2L)): κ × "
                    f"{k['tank-mirror-2d-n39'] / k['walls-mirror-2d-n39']:.3f} of the closed box, about 16 times the "
                    "periodic box's.")
    text.append("Verdict on the paper's question: walls imposed on the fluid's own unknowns (mirror images, "
                "extrapolated pressures) do not change the conditioning significantly against a free surface of the "
                "same set; against a periodic box they multiply κ by four, as any boundary with p' = 0 does, and "
                "p = 0 on a free surface by four again"
                + ("; wall particles that are unknowns themselves enlarge the box and κ with it" if unknowns else "")
                + ". See §5 in the table above for the criterion.")
    return text + [""]


def _or_dash(value, digits: int = 8) -> str:
    return "—" if value is None or not np.isfinite(float(value)) else f"{float(value):.{digits}g}"


def write_study(runs: dict, found: list[Finding], output: str, figures: list[tuple], meta: dict) -> str:
    from ..output.results import replacing

    lines = ["# The paper's §4, measured", "",
             f"sph_slepc {meta['version']}, {meta['date']}, {meta['ranks']} MPI rank(s), {meta['seconds']:.0f} s"
             + (" — **--quick: reduced sizes, not the paper's numbers**" if meta["quick"] else "") + ".", "",
             "Wendland C2, h/δr = 2 unless a set says otherwise. The paper's ISPH snapshots are not distributed; "
             "real PySPH runs stand for them (its SISPH Taylor–Green run at t = 0.5 and its TVF cavity at steady "
             "state, docs/real-runs.md) and decide the verdicts; the sets that stood in before (jittered and "
             "shifted 39 × 39 lattices, the 101 × 101 lattice carried by the exact Taylor–Green map to "
             "t = 0.2 L/U) are kept as rows labelled stand-in. Each set links its report.", "",
             "## The paper's statements and what this tool finds", "",
             "| § | the paper | measured here | criterion | verdict |", "| --- | --- | --- | --- | --- |"]
    for f in found:
        cells = (c.replace("|", "\\|") for c in (f.paper, f.measured, f.criterion))  # a | would end the cell
        lines.append(f"| {f.section} | " + " | ".join(cells) + f" | **{f.verdict}** |")
    lines += ["", "## The sets", ""] + sets_table(runs) + [""] + walls_section(runs)
    if figures:
        lines += ["## Overlays (the paper's Figs. 8–11)", ""]
        for title, files in figures:
            lines.append(f"### {title}")
            lines.append("")
            lines += [f"![{os.path.splitext(os.path.basename(p))[0]}]({os.path.basename(p)})" for p in files]
            lines.append("")
    path = os.path.join(output, "paper-study.md")
    with replacing(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines) + "\n")
    return path


def overlays(output: str) -> list[tuple]:
    """The Figs. 8–11 overlays of the results in ``output``: [(title, [png paths])]."""
    from ..output.compare import compare

    done = []
    for stem, title, names in FIGURES:
        paths = [os.path.join(output, f"{n}.h5") for n in names if os.path.exists(os.path.join(output, f"{n}.h5"))]
        if len(paths) < 2:
            continue
        files = compare(paths, None, os.path.join(output, stem))["files"]
        done.append((title, [p for p in files if p.endswith(".png")]))
    return done


def run_study(comm, cases: str, output: str, quick: bool = False, log=print) -> str | None:
    """Run the study; the path of paper-study.md on rank 0 (None elsewhere)."""
    from .. import __version__

    t0 = time.perf_counter()
    say = log if comm.rank == 0 else (lambda *_: None)
    paths = case_paths(cases)
    say(f"paper study: {len(paths)} sets from {cases}{' (quick)' if quick else ''} into {output}")
    runs = run_sets(paths, output, comm, quick, say)
    if comm.rank != 0:
        return None
    figures = overlays(output)
    found = findings(runs, quick)
    meta = {"version": __version__, "date": time.strftime("%Y-%m-%d", time.gmtime()), "ranks": comm.size,
            "seconds": time.perf_counter() - t0, "quick": quick}
    path = write_study(runs, found, output, figures, meta)
    for f in found:
        say(f"  {f.section}: {f.verdict}: {f.paper}")
    say(f"written {path}")
    return path


def main(argv: list[str]) -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    default_cases = os.path.normpath(os.path.join(here, "..", "..", "..", "cases", "paper"))
    ap = argparse.ArgumentParser(prog=PROG, description="run the paper's §4 and write paper-study.md")
    ap.add_argument("--cases", default=default_cases, help="folder of the case files (default: cases/paper)")
    ap.add_argument("--output", default=os.path.join("results", "paper"), help="folder of the results (default: results/paper)")
    ap.add_argument("--quick", action="store_true", help="reduced sizes (for tests; not the paper's numbers)")
    args, status = parse_subcommand(ap, argv)
    if args is None:
        return status
    import sys

    from mpi4py import MPI

    from ..config import CaseError
    from ..solve.petsc.eigen import NotConvergedError

    if not case_paths(args.cases):
        print(f"sph_slepc paper: --cases: no case files (*.yaml) in {args.cases}", file=sys.stderr)
        return 2
    try:
        run_study(MPI.COMM_WORLD, args.cases, args.output, args.quick)
    except CaseError as exc:
        if MPI.COMM_WORLD.rank == 0:
            print(f"sph_slepc paper: {exc}", file=sys.stderr)
        return 2
    except NotConvergedError as exc:
        if MPI.COMM_WORLD.rank == 0:
            print(f"sph_slepc paper: {exc}; the study is not written", file=sys.stderr)
        return 1
    return 0
