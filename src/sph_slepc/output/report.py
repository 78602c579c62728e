"""A Markdown report of one results file, written beside it (``NAME.md`` next to ``NAME.h5``).

Sections: the particle set; the conditioning (λ_min, λ_max, κ, numerical with error estimates,
beside the exact (20) and approximate (30)-(31), (36), (48) values, or the free-surface estimate);
on lattices with a full spectrum, the distinct eigenvalues with multiplicities, numerical,
exact (20) and approximate (29); the preconditioned spectra and CG solves (``solve.preconditioners``);
the solver statistics and timings; the figures (PNG files of
``plots.write_plots``, linked by their names, so the folder can be moved whole).
"""
from __future__ import annotations

import os

import numpy as np

from .results import read_results, replacing

#: Rows of a table shown before the rest goes into a collapsed <details> block.
SHOWN_ROWS = 12
#: Eigenvalues within this fraction of the largest are one distinct value.
DISTINCT_RTOL = 1e-8


def write_report(results_path: str, figures: list[str] | None = None) -> str:
    """Write ``STEM.md`` beside ``results_path`` (atomically) and return its path; ``figures``:
    the PNG files to link (default: every ``STEM-*.png`` there)."""
    stem = os.path.splitext(results_path)[0]
    if figures is None:
        folder = os.path.dirname(os.path.abspath(results_path))
        prefix = os.path.basename(stem) + "-"
        figures = sorted(os.path.join(folder, f) for f in os.listdir(folder)
                         if f.startswith(prefix) and f.endswith(".png"))
    text = report_text(read_results(results_path), os.path.basename(results_path), figures)
    path = stem + ".md"
    with replacing(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return path


def report_text(r: dict, results_name: str, figures: list[str] = ()) -> str:
    """The report of the results dict ``r`` (``read_results``) as Markdown."""
    parts = [f"# {r.get('case_name', results_name)}\n",
             f"sph_slepc {r.get('sph_slepc_version', '?')} (PETSc {r.get('petsc_version', '?')}, "
             f"SLEPc {r.get('slepc_version', '?')}) on {r.get('mpi_size', '?')} rank(s); results in "
             f"`{results_name}`.\n",
             _particle_set(r), _conditioning(r), _distinct(r), _preconditioned(r), _solver(r), _figures(figures)]
    return "\n".join(p for p in parts if p)


def _table(header: list[str], rows: list[list], shown: int | None = None) -> str:
    def line(cells):
        return "| " + " | ".join(str(c) for c in cells) + " |"

    lines = [line(header), line(["---"] * len(header))]
    body = [line(row) for row in rows]
    if shown is None or len(body) <= shown:
        return "\n".join(lines + body) + "\n"
    rest = "\n".join(lines + body[shown:])
    return ("\n".join(lines + body[:shown]) + f"\n\n<details><summary>{len(body) - shown} more rows</summary>\n\n"
            + rest + "\n\n</details>\n")


def _g(value, digits: int = 10) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return "—"
    return "—" if not np.isfinite(value) else f"{value:.{digits}g}"


def _particle_set(r: dict) -> str:
    boundaries = "periodic" if r.get("periodic") else f"free surface ({r.get('free_surface', 'neumann')})"
    if r.get("walls"):
        boundaries = f"{r['walls']}; elsewhere {boundaries}"
    rows = [
        ["particles N", r.get("n_particles")], ["dimension d", r.get("dim")],
        ["kernel", f"{r.get('kernel')}, h/δr = {_g(r.get('h_over_dr'), 6)}, σ/δr = {_g(r.get('sigma', np.nan) / r.get('spacing', 1.0), 6)}"],
        ["spacing δr", _g(r.get("spacing"), 6)], ["boundaries", boundaries],
        ["operator", _operator(r)],
        ["non-zeros of −L (all particles)", f"{r.get('nnz')} ({r.get('nnz', 0) / max(1, r.get('n_particles', 1)):.1f} a row)"],
        ["connected components", r.get("n_components")],
    ]
    volumes = r.get("particles", {}).get("volumes")
    if volumes is not None and len(volumes) and np.ptp(volumes) > 0:
        rows.append(["volumes", f"per particle, {volumes.min():.6g} to {volumes.max():.6g} (the symmetrised S is solved)"])
    if "surface_rule" in r:
        rows.append(["free-surface particles (p = 0)", f"{r.get('n_surface')} by {r['surface_rule']}"])
    if "n_wall" in r:
        rows.append(["unknowns", f"{r.get('n_fluid')} fluid and {r['n_wall']} wall particles"])
    if "kappa_lower_bound" in r:
        detached = int(r.get("n_detached", 0))
        which = "κ" if r.get("symmetric", True) else "κ₂"
        rows.append([f"{which} from one indicator (lower bound)", f"{_g(r['kappa_lower_bound'], 4)}" + (
            f": {detached} nearly detached particle(s) (the run's warning)" if detached else "")])
    case = str(r.get("case", "")).rstrip()
    return ("## The particle set\n\n" + _table(["", ""], rows)
            + f"\n<details><summary>case file</summary>\n\n```yaml\n{case}\n```\n\n</details>\n")


def _operator(r: dict) -> str:
    return {"deflated": "−L, its null space deflated", "pinned": "−L without particle 0 (pinned pressure)",
            "dirichlet": "−L on the particles off the surface (p = 0 on it)",
            "unknowns": "−L on the fluid and wall particles (the wall particles unknowns too)"}.get(r.get("operator"), str(r.get("operator")))


def _conditioning(r: dict) -> str:
    theory, solves = r.get("theory", {}), r.get("solver", {})
    lattice = "condition_number_exact" in theory
    free = "lambda_min_free_surface" in theory
    header = ["", "numerical", "relative error estimate"]
    if lattice:
        header += ["exact (20)", "(30)-(31)", "(36)", "(48)"]
    if free:
        header += [f"lowest {r.get('free_surface', 'neumann')} mode, Eq. (27), and (35)"]
    rows = []
    for key, label in (("lambda_min", "λ_min"), ("lambda_max", "λ_max"), ("condition_number", "κ")):
        estimate = (r.get("condition_number_error_estimate") if key == "condition_number"
                    else solves.get(key, {}).get("relative_error_estimate"))
        row = [label, _g(r.get(key), 12), _g(estimate, 2)]
        if lattice:
            row += [_g(theory.get(f"{key}_exact"), 12)] + [_g(theory.get(f"{key}_{eq}"), 8) for eq in ("eq30_31", "eq36", "eq48")]
        if free:
            row.append(_g(theory.get({"lambda_min": "lambda_min_free_surface", "lambda_max": "lambda_max_eq35",
                                      "condition_number": "condition_number_free_surface"}[key]), 8))
        rows.append(row)
    if not r.get("symmetric", True):  # κ₂ and the asymmetry of a non-symmetric operator
        rows.append(["κ₂ = σ_max/σ_min", _g(r.get("condition_number_2"), 12),
                     _g(r.get("condition_number_2_error_estimate"), 2)] + [""] * (len(header) - 3))
        rows.append(["‖A − Aᵀ‖_F/‖A‖_F", _g(r.get("asymmetry"), 4), ""] + [""] * (len(header) - 3))
    text = "## Conditioning\n\nEigenvalues in units of 1/δr² as computed (δr = the case's spacing).\n\n" + _table(header, rows)
    if lattice and np.isfinite(r.get("condition_number", np.nan)):
        text += (f"\nκ numerical against exact (20): relative difference "
                 f"{r['condition_number'] / theory['condition_number_exact'] - 1:+.2e}.\n")
    if free:
        lengths = np.atleast_1d(theory.get("free_surface_lengths", []))
        text += (f"\nThe free-surface estimate takes the lowest mode of a {' × '.join(f'{x:g}' for x in lengths)} box "
                 "(docs/theory.md, \"Free surfaces\"); it is an approximation, off by O(δr/L).\n")
    return text


def _distinct(r: dict) -> str:
    """Distinct values with multiplicities: numerical (full spectrum), exact (20), (29)."""
    theory = r.get("theory", {})
    eigenvalues = r.get("spectrum", {}).get("eigenvalues")
    if eigenvalues is None or "condition_number_exact" not in theory or theory.get("packing") != "cubic":
        return ""
    from .. import theory as th
    from ..kernels import make_kernel

    kernel = make_kernel(str(r["kernel"]), int(r["dim"]), float(r["h_over_dr"]), float(r["spacing"]))
    numerical = distinct_nonzero(np.asarray(eigenvalues))
    exact = distinct_nonzero(np.asarray(theory.get("eigenvalues_exact", [])))
    approx = th.approx_table(kernel, int(r["dim"]), int(theory["n"]), float(r["spacing"]))
    spacing2 = float(r["spacing"]) ** 2
    count = max(len(numerical[0]), len(exact[0]), len(approx))
    rows = []
    for i in range(count):
        row = [i + 1]
        for values, mult in (numerical, exact):
            row += [_g(values[i], 12), mult[i]] if i < len(values) else ["", ""]
        row += ([f"({', '.join(map(str, approx[i]['k']))})", approx[i]["multiplicity"], _g(approx[i]["lambda"] / spacing2, 12)]
                if i < len(approx) else ["", "", ""])
        rows.append(row)
    return (f"## Distinct non-zero eigenvalues\n\n{len(numerical[0])} numerical, {theory.get('n_distinct_exact')} "
            f"exact (20), {theory.get('n_distinct_approx')} by (29) (which merges modes of equal Σk_j²), "
            f"bound (23): {theory.get('bound_eq23')}.\n\n"
            + _table(["#", "numerical", "mult.", "exact (20)", "mult.", "(29): k", "mult.", "(29) λ"], rows, SHOWN_ROWS))


def distinct_nonzero(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``theory.distinct_values`` of an ascending spectrum past its null space: values within
    ``DISTINCT_RTOL`` of the largest are one, and those below it are zero."""
    from ..theory import distinct_values

    if len(values) == 0:
        return np.zeros(0), np.zeros(0, dtype=int)
    tol = DISTINCT_RTOL * values[-1]
    return distinct_values(values[values > tol], rtol=0.0, atol=tol)


def _preconditioned(r: dict) -> str:
    """What the pressure solver sees: κ of M⁻¹(−L) and the CG solve, per preconditioner."""
    studied = r.get("preconditioned", {})
    if not studied:
        return ""
    first = next(iter(studied.values()))
    if first.get("method") == "gmres":
        rows = [[name, s.get("preconditioner", ""), s.get("gmres_iterations"), s.get("refinements"),
                 _g(s.get("ppe_residual"), 2), _g(s.get("setup_seconds"), 3), _g(s.get("solve_seconds"), 3)]
                for name, s in studied.items()]
        return ("## What the pressure solver sees\n\nRight-preconditioned GMRES on A p = b (the operator is not "
                "symmetric; b " + str(first.get("ppe_rhs", "")) + ", its left-null component removed) to the true "
                f"relative residual {_g(first.get('ppe_rtol'), 2)}.\n\n"
                + _table(["M", "which M", "GMRES iterations", "restarts", "residual", "setup s", "solve s"], rows))
    rows = [[name, s.get("preconditioner", ""), s.get("method"), _g(s.get("lambda_min"), 6), _g(s.get("lambda_max"), 6),
             _g(s.get("condition_number"), 6), s.get("cg_iterations"), s.get("cg_bound_iterations"),
             _g(s.get("cg_setup_seconds"), 3), _g(s.get("cg_solve_seconds"), 3)] for name, s in studied.items()]
    return ("## What the pressure solver sees\n\nCG on −L p = b (b " + str(first.get("ppe_rhs", "")) + ", of zero mean) "
            f"to the relative residual {_g(first.get('ppe_rtol'), 2)}; the bound is ⌈½√κ ln(2/ε)⌉.\n\n"
            + _table(["M", "which M", "κ by", "λ_min", "λ_max", "κ", "CG iterations", "bound", "setup s", "solve s"], rows))


def _solver(r: dict) -> str:
    solves = r.get("solver", {})
    rows = []
    for key in ("lambda_min", "lambda_max", "sigma_min", "sigma_max"):
        s = solves.get(key)
        if not s:
            continue
        value = s.get("value", s.get("value_real"))
        if s.get("value_imag"):
            value = complex(s["value_real"], s["value_imag"])
        rows.append([key, s.get("method"), _g(value, 15) if not isinstance(value, complex) else f"{value:.12g}",
                     _g(s.get("error_estimate"), 2),
                     _g(s.get("tol"), 2), s.get("iterations"), s.get("matvecs") if s.get("matvecs", -1) >= 0 else "—",
                     s.get("converged_reason"), _g(s.get("residual_tol"), 2)])
    timings = solves.get("timings", {})
    text = "## Solver\n\n"
    if rows:
        text += _table(["end", "method", "value", "error estimate", "tol", "iterations", "products",
                        "converged reason", "residual tol"], rows)
    if timings:
        text += "\nSeconds per stage (slowest rank): " + ", ".join(f"{k} {v:.3g}" for k, v in timings.items()) + ".\n"
    return text


def _figures(figures) -> str:
    if not figures:
        return ""
    lines = ["## Figures\n"]
    for path in figures:
        name = os.path.basename(path)
        title = os.path.splitext(name)[0].rsplit("-", 1)[-1]
        lines.append(f"![{title}]({name})\n")
    return "\n".join(lines)
