"""``python -m sph_slepc theory --dim D --n N --kernel NAME --h-over-dr H [--packing P] [--json]``

The lattice theory alone, for a perfect periodic lattice of spacing δr = 1 (no matrix, no
PETSc): the exact extreme eigenvalues, condition number and distinct eigenvalues of Eq. (20),
the approximations (30)-(31), (34)-(36), (47)-(48) and the table of Eq. (29).  Eigenvalues are
in units of 1/δr².  Exit status 0, or 2 for bad arguments (one line on stderr).
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from . import theory
from .kernels import KERNEL_NAMES, make_kernel
from .particles import PACKINGS, Lattice

PROG = "python -m sph_slepc theory"
#: Largest lattices answered (memory of the FFT grids: ~20 bytes per particle, cubic; the other
#: packings keep full complex grids per basis site).
MAX_PARTICLES = {"cubic": 10**8, "other": 10**7}
_PACKING_DIM = {"hexagonal": 2, "bcc": 3, "fcc": 3}
_TABLE_ROWS_SHOWN = 25  # per end of a long table in the readable output


class _Stop(Exception):
    def __init__(self, status: int, message: str | None = None):
        super().__init__(message)
        self.status, self.message = status, message


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _Stop(2, message)

    def exit(self, status=0, message=None):
        raise _Stop(status, message)


def _dim(text: str) -> int:
    if text not in ("1", "2", "3"):
        raise argparse.ArgumentTypeError(f"must be 1, 2 or 3, not {text!r}")
    return int(text)


def _n(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be an integer >= 2 (particles per direction), not {text!r}")
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number, not {text!r}")
    return value


def _parser() -> _Parser:
    p = _Parser(prog=PROG, allow_abbrev=False,
                description="Exact (20) and approximate spectrum of minus the SPH Laplacian on a "
                            "periodic lattice of spacing δr = 1.")
    p.add_argument("--dim", type=_dim, required=True, help="space dimension: 1, 2 or 3")
    p.add_argument("--n", type=_n, required=True, help="particles (cells) per direction, >= 2")
    p.add_argument("--kernel", choices=KERNEL_NAMES, required=True, help="smoothing kernel")
    p.add_argument("--h-over-dr", type=_positive, required=True, help="smoothing length h/δr")
    p.add_argument("--packing", choices=PACKINGS, default="cubic",
                   help="cubic (default, any dim), hexagonal (dim 2), bcc or fcc (dim 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--exact-table", action="store_true",
                   help="also list every distinct exact eigenvalue (20) with its multiplicity")
    return p


def parse_args(argv: list[str]):
    """Parsed and validated arguments plus the kernel and lattice (raises _Stop)."""
    args = _parser().parse_args(argv)
    need = _PACKING_DIM.get(args.packing)
    if need is not None and args.dim != need:
        raise _Stop(2, f"argument --packing: {args.packing} needs --dim {need}, not {args.dim}")
    lattice = Lattice(args.dim, args.n, packing=args.packing)
    limit = MAX_PARTICLES["cubic" if args.packing == "cubic" else "other"]
    if lattice.n_particles > limit:
        raise _Stop(2, f"argument --n: {lattice.n_particles:.3g} particles, at most {limit:.0e} "
                       f"for the {args.packing} packing")
    kernel = make_kernel(args.kernel, args.dim, args.h_over_dr)
    try:
        theory.stencil(kernel, lattice)  # the support's size guard
    except ValueError as exc:
        raise _Stop(2, f"argument --h-over-dr: {exc}") from None
    return args, kernel, lattice


def _exact_rows(exact: theory.DistinctSpectrum) -> list[dict]:
    """Distinct non-zero exact eigenvalues, ascending: {"k" (cubic), "multiplicity", "lambda"}."""
    pos = exact.values > 0.0
    columns = [exact.multiplicities[pos].tolist(), exact.values[pos].tolist()]
    with theory.paused_gc():
        if exact.k is None:
            return [{"multiplicity": m, "lambda": v} for m, v in zip(*columns)]
        return [{"k": k, "multiplicity": m, "lambda": v} for k, m, v in zip(exact.k[pos].tolist(), *columns)]


def report(kernel, lattice, exact_table: bool = False) -> dict:
    """The JSON object of the command (keys of docs/interfaces: lambda_min, lambda_max,
    condition_number with exact/approx, condition_number_eq36/48, sigma, F_inf,
    distinct_eigenvalues, approx_table) with the accidental coincidences, and ``exact_table``
    when asked for."""
    t = theory.lattice_theory(kernel, lattice)
    s = t.summary
    cubic = lattice.packing == "cubic"
    exact = t.exact
    out = {
        key: s[key] for key in ("dim", "n", "packing", "n_particles", "kernel", "h_over_dr")
    }
    out.update({
        "lambda_min": {"exact": s["lambda_min_exact"], "approx": s["lambda_min_eq30"],
                       "eq34": s["lambda_min_eq34"], "eq47": s["lambda_min_eq47"]},
        "lambda_max": {"exact": s["lambda_max_exact"], "approx": s["lambda_max_eq31"],
                       "eq35": s["lambda_max_eq35"]},
        "condition_number": {"exact": s["condition_number_exact"], "approx": s["condition_number_eq30_31"],
                             "eq36": s["condition_number_eq36"], "eq48": s["condition_number_eq48"]},
        "condition_number_eq36": s["condition_number_eq36"],
        "condition_number_eq48": s["condition_number_eq48"],
        "sigma": s["sigma"],
        "F_inf": s["F_inf"],
        "n_zero_eigenvalues": s["n_zero_exact"],
        "distinct_eigenvalues": {
            "exact": s["n_distinct_exact"],
            "approx": s["n_distinct_approx"],
            "bound_eq23": s["bound_eq23"],
            "accidental_coincidences": exact.coincidences if cubic else None,
        },
        "approx_table": t.approx_table,
    })
    if exact_table:
        out["exact_table"] = _exact_rows(exact)
    return _finite_or_none(out)


def _finite_or_none(value):
    """NaN (not defined for this packing / disconnected graph) -> None (JSON null), in the
    scalars (the tables are finite)."""
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fmt(value, digits: int = 12) -> str:
    return "—" if value is None else f"{value:.{digits}g}"


def _table(rows: list[dict], columns, title: str) -> list[str]:
    lines = [title, "  " + "".join(f"{name:>{width}}" for name, _, width in columns)]
    body = rows
    if len(rows) > 2 * _TABLE_ROWS_SHOWN + 10:
        body = rows[:_TABLE_ROWS_SHOWN] + [None] + rows[-_TABLE_ROWS_SHOWN:]
    for row in body:
        if row is None:
            lines.append(f"  ... {len(rows) - 2 * _TABLE_ROWS_SHOWN} rows left out (--json gives all)")
        else:
            lines.append("  " + "".join(f"{fmt(row):>{width}}" for _, fmt, width in columns))
    return lines


def readable(r: dict) -> str:
    """The report as text."""
    lines = [
        f"SPH Laplacian on a periodic {r['packing']} lattice: d = {r['dim']}, n = {r['n']} "
        f"({r['n_particles']} particles), {r['kernel']}, h/δr = {r['h_over_dr']:g}, δr = 1",
        f"σ/δr = {_fmt(r['sigma'])}, F∞ = {_fmt(r['F_inf'])}; eigenvalues in 1/δr²",
        "",
        f"  {'':18}{'exact (20)':>20}{'(30)/(31)':>20}{'(34)/(35)/(36)':>20}{'(47)/(35)/(48)':>20}",
    ]
    lm, lM, kc = r["lambda_min"], r["lambda_max"], r["condition_number"]
    for label, values in (("lambda_min", (lm["exact"], lm["approx"], lm["eq34"], lm["eq47"])),
                          ("lambda_max", (lM["exact"], lM["approx"], lM["eq35"], lM["eq35"])),
                          ("condition number", (kc["exact"], kc["approx"], kc["eq36"], kc["eq48"]))):
        lines.append(f"  {label:18}" + "".join(f"{_fmt(v):>20}" for v in values))
    if r["n_zero_eigenvalues"] != 1:
        lines.append(f"  {r['n_zero_eigenvalues']} zero eigenvalues: the neighbour graph is disconnected")
    d = r["distinct_eigenvalues"]
    lines += ["", f"distinct non-zero eigenvalues: exact (20) {d['exact']}, approx (29) {_fmt(d['approx'])}, "
                  f"bound (23) {_fmt(d['bound_eq23'])}"]
    if d["accidental_coincidences"] is not None:
        if not d["accidental_coincidences"]:
            lines.append("accidental coincidences of (20): none")
        for c in d["accidental_coincidences"]:
            members = ", ".join(f"{tuple(k)} ×{m}" for k, m in zip(c["k"], c["multiplicity"]))
            lines.append(f"accidental coincidence of (20): λ = {_fmt(c['lambda'])}: {members}")
    if r["approx_table"] is not None:
        columns = (("k", lambda row: str(tuple(row["k"])), 18), ("multiplicity", lambda row: str(row["multiplicity"]), 14),
                   ("K δr", lambda row: _fmt(row["K"], 10), 20), ("δr² λ (29)", lambda row: _fmt(row["lambda"], 12), 22))
        total = sum(row["multiplicity"] for row in r["approx_table"])
        lines += [""] + _table(r["approx_table"], columns,
                               f"Eq. (29): {len(r['approx_table'])} distinct values, multiplicities sum to {total}")
    if "exact_table" in r:
        columns = ((("k", lambda row: str(tuple(row["k"])), 18),) if r["packing"] == "cubic" else ()) + (
            ("multiplicity", lambda row: str(row["multiplicity"]), 14),
            ("δr² λ (20)", lambda row: _fmt(row["lambda"], 15), 24))
        total = sum(row["multiplicity"] for row in r["exact_table"])
        lines += [""] + _table(r["exact_table"], columns,
                               f"Eq. (20): {len(r['exact_table'])} distinct non-zero values, multiplicities sum to {total}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    try:
        args, kernel, lattice = parse_args(argv)
    except _Stop as stop:
        if stop.message:
            print(f"{PROG}: {stop.message.strip()}", file=sys.stderr if stop.status else sys.stdout)
        return stop.status
    r = report(kernel, lattice, exact_table=args.exact_table)
    with theory.paused_gc():
        print(json.dumps(r, check_circular=False) if args.json else readable(r))
    return 0
