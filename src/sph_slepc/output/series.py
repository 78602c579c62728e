"""The results of a series of snapshots (``python -m sph_slepc series``): one HDF5 file for the
whole series (layout: docs/results-file.md, "A series"), its plots and its Markdown report.

``Series`` holds one row a finished snapshot (``row_of`` a run's ``Results``) and the snapshots
that failed; ``write_series`` writes it to a temporary file renamed over the file (after every
snapshot: a kill loses at most the one running), ``read_series`` reads it back (``--resume``).
``write_series_plots`` draws κ, λ_min and λ_max (with error bars where they are visible), the
PPE iterations of each preconditioner and N against the time (the snapshot index when the files
state no time); ``write_series_report`` writes ``STEM.md``: the summary (κ's range, where κ is
largest, ...) and a table of the snapshots.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import h5py
import numpy as np

from .. import __version__
from .report import _g
from .results import replacing, write_atomically, write_versions

#: The per-snapshot datasets of ``series/`` (floats and integers; ``source`` is a string).
COLUMNS = ("time", "index", "n_particles", "condition_number", "condition_number_error_estimate", "lambda_min",
           "lambda_min_error_estimate", "lambda_max", "lambda_max_error_estimate", "n_surface", "eigen_seconds",
           "seconds", "warm_started", "lambda_max_reduced", "kappa_lower_bound", "n_detached", "source")
#: Columns a series file written before them may lack, and what they read as.
LATER_COLUMNS = {"kappa_lower_bound": np.nan, "n_detached": 0, "lambda_max_reduced": 0}
#: Columns of non-symmetric operators only (κ₂ = σ_max/σ_min).
NONSYMMETRIC_COLUMNS = ("condition_number_2", "condition_number_2_error_estimate")
_INTEGER = {"index": np.int64, "n_particles": np.int64, "n_surface": np.int64, "warm_started": np.int8,
            "lambda_max_reduced": np.int8,
            "n_detached": np.int64}
#: A relative error below this is drawn without error bars (they would be thinner than the line).
VISIBLE_ERROR = 1e-3


@dataclass
class Series:
    """A series' results: the case, how its files were found and ordered, one row (a dict of
    ``COLUMNS``, maybe ``NONSYMMETRIC_COLUMNS`` and ``ppe_iterations`` {name: its}) a finished
    snapshot, and the failed ones ({index, time, source, kind, reason})."""

    case_text: str
    case_name: str
    pattern: str
    ordering: str
    ordering_text: str
    n_snapshots: int
    rows: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    versions: dict = field(default_factory=dict)  # petsc, slepc (sph_slepc: this one's, when written)
    mpi_size: int = 1
    coordinates: str = ""  # the file coordinates that vary in the first snapshot read ("x, y")
    coordinates_source: str = ""  # that snapshot

    @property
    def done(self) -> set:
        """The sources of the finished snapshots."""
        return {row["source"] for row in self.rows}

    def add(self, row: dict) -> None:
        """A finished snapshot's row, in place of an earlier failure of the same source."""
        self.failed = [f for f in self.failed if f["source"] != row["source"]]
        self.rows = sorted([r for r in self.rows if r["source"] != row["source"]] + [row], key=lambda r: r["index"])

    def fail(self, record: dict) -> None:
        self.failed = sorted([f for f in self.failed if f["source"] != record["source"]] + [record],
                             key=lambda f: f["index"])


def row_of(results, index: int, time: float, source: str, seconds: float, warm_started: int) -> dict:
    """The row of one snapshot's run (``output.results.Results``): its values, their relative error
    estimates, N, the surface particles, the eigen-solve's and the whole run's seconds, and how many
    earlier snapshots its solves started from (``warm_started``: 0 cold, 1, 2), whether its λ_max was
    solved for the top two values from the previous top two (``lambda_max_reduced``, docs/solvers.md §3),
    and κ's lower bound from
    one indicator with the particles of a nearly detached group (``pipeline._nearly_detached``)."""
    solves = results.solves
    row = {
        "time": float(time), "index": int(index), "n_particles": int(results.n_particles),
        "condition_number": float(results.condition_number),
        "condition_number_error_estimate": float(results.condition_number_error_estimate),
        "lambda_min": float(np.real(results.lambda_min)), "lambda_max": float(np.real(results.lambda_max)),
        "lambda_min_error_estimate": float(solves.get("lambda_min", {}).get("relative_error_estimate", np.nan)),
        "lambda_max_error_estimate": float(solves.get("lambda_max", {}).get("relative_error_estimate", np.nan)),
        "n_surface": int(results.n_surface), "eigen_seconds": float(results.timings.get("extremes", np.nan)),
        "seconds": float(seconds), "warm_started": int(warm_started),
        "lambda_max_reduced": int(bool(solves.get("lambda_max", {}).get("reduced", False))),
        "kappa_lower_bound": float(results.kappa_lower_bound), "n_detached": int(results.n_detached), "source": source,
    }
    if not results.symmetric:
        row["condition_number_2"] = float(results.condition_number_2)
        row["condition_number_2_error_estimate"] = float(results.condition_number_2_error_estimate)
    if results.preconditioned:
        row["ppe_iterations"] = {name: int(v.get("cg_iterations", v.get("gmres_iterations", -1)))
                                 for name, v in results.preconditioned.items()}
    return row


def write_series(series: Series, path: str) -> None:
    """Write ``series`` to ``path`` atomically (temporary file, then rename), rows in time order."""
    write_atomically(path, _fill, series)


def _fill(f: h5py.File, s: Series) -> None:
    a = f.attrs
    a["kind"] = "series"
    a["case"] = s.case_text
    a["case_name"] = s.case_name
    a["pattern"] = s.pattern
    a["ordering"] = s.ordering
    a["ordering_text"] = s.ordering_text
    a["n_snapshots"] = s.n_snapshots
    a["n_done"] = len(s.rows)
    a["n_failed"] = len(s.failed)
    a["mpi_size"] = s.mpi_size
    a["coordinates"] = s.coordinates
    a["coordinates_source"] = s.coordinates_source
    write_versions(a, s.versions)
    g = f.create_group("series")
    rows = s.rows
    for key in COLUMNS:
        values = [r[key] for r in rows]
        if key == "source":
            g.create_dataset(key, data=np.array(values, dtype=object), dtype=h5py.string_dtype())
        else:
            g.create_dataset(key, data=np.array(values, dtype=_INTEGER.get(key, float)))
    if any(key in r for r in rows for key in NONSYMMETRIC_COLUMNS):
        for key in NONSYMMETRIC_COLUMNS:
            g.create_dataset(key, data=np.array([r.get(key, np.nan) for r in rows], dtype=float))
    names = sorted({name for r in rows for name in r.get("ppe_iterations", {})})
    if names:
        p = g.create_group("ppe_iterations")
        for name in names:
            p.create_dataset(name, data=np.array([r.get("ppe_iterations", {}).get(name, -1) for r in rows], np.int64))
    if s.failed:
        h = f.create_group("failed")
        h.create_dataset("index", data=np.array([x["index"] for x in s.failed], np.int64))
        h.create_dataset("time", data=np.array([x["time"] for x in s.failed], float))
        for key in ("source", "kind", "reason"):
            h.create_dataset(key, data=np.array([x[key] for x in s.failed], dtype=object), dtype=h5py.string_dtype())


def _text(value) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def read_series(path: str) -> Series:
    """A series file back as a ``Series``; ValueError (one line) when ``path`` is not one."""
    with h5py.File(path, "r") as f:
        a = f.attrs
        if _text(a.get("kind", "")) != "series" or "series" not in f:
            raise ValueError(f"{path}: not a series file (no series group; a single run's results?)")
        g = f["series"]
        n_rows = len(g["index"])
        columns = {key: g[key][()] if key in g else np.full(n_rows, LATER_COLUMNS[key]) for key in COLUMNS}
        for key in NONSYMMETRIC_COLUMNS:
            if key in g:
                columns[key] = g[key][()]
        ppe = {name: g["ppe_iterations"][name][()] for name in g["ppe_iterations"]} if "ppe_iterations" in g else {}
        rows = []
        for i in range(len(columns["index"])):
            row = {key: (_text(v[i]) if key == "source" else int(v[i]) if key in _INTEGER else float(v[i]))
                   for key, v in columns.items()}
            if ppe:
                row["ppe_iterations"] = {name: int(v[i]) for name, v in ppe.items()}
            rows.append(row)
        failed = []
        if "failed" in f:
            h = f["failed"]
            for i in range(len(h["index"])):
                failed.append({"index": int(h["index"][i]), "time": float(h["time"][i]),
                               **{key: _text(h[key][i]) for key in ("source", "kind", "reason")}})
        versions = {k[: -len("_version")]: _text(v) for k, v in a.items()
                    if k.endswith("_version") and k != "sph_slepc_version"}
        return Series(_text(a["case"]), _text(a["case_name"]), _text(a["pattern"]), _text(a["ordering"]),
                      _text(a["ordering_text"]), int(a["n_snapshots"]), rows, failed, versions, int(a["mpi_size"]),
                      _text(a.get("coordinates", "")), _text(a.get("coordinates_source", "")))


# -- plots ----------------------------------------------------------------------------------------
def _abscissa(s: Series) -> tuple[np.ndarray, str]:
    """The time of each row, or its snapshot index when any time is unknown."""
    t = np.array([r["time"] for r in s.rows], float)
    if len(t) and np.all(np.isfinite(t)):
        return t, "time t"
    return np.array([r["index"] for r in s.rows], float), "snapshot index"


def _column(s: Series, key: str) -> np.ndarray:
    return np.array([r.get(key, np.nan) for r in s.rows], float)


def _largest(values: np.ndarray) -> float:
    """The largest finite value, NaN when there is none (a full spectrum has no error estimate)."""
    finite = values[np.isfinite(values)]
    return float(finite.max()) if len(finite) else np.nan


def _with_errors(ax, x, y, relative, label, **style):
    """``y`` against ``x``, with error bars ``|y| × relative`` when any is visible."""
    if np.nanmax(np.r_[relative, 0.0]) > VISIBLE_ERROR:
        ax.errorbar(x, y, yerr=np.abs(y) * np.nan_to_num(relative), fmt="o-", ms=4, capsize=3, label=label, **style)
    else:
        ax.plot(x, y, "o-", ms=4, label=label, **style)


def _figures(s: Series) -> list:
    x, xlabel = _abscissa(s)

    def kappa(ax):
        _with_errors(ax, x, _column(s, "condition_number"), _column(s, "condition_number_error_estimate"),
                     "κ = λ_max/λ_min" if "condition_number_2" not in s.rows[0] else "κ_eig")
        if "condition_number_2" in s.rows[0]:
            _with_errors(ax, x, _column(s, "condition_number_2"), _column(s, "condition_number_2_error_estimate"),
                         "κ₂ = σ_max/σ_min")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("condition number κ")
        ax.legend()

    def lambdas(axes):
        for ax, key, name in zip(axes, ("lambda_min", "lambda_max"), (r"$\lambda_{min}$", r"$\lambda_{max}$")):
            _with_errors(ax, x, _column(s, key), _column(s, f"{key}_error_estimate"), name)
            ax.set_ylabel(name)
            ax.legend()
        axes[-1].set_xlabel(xlabel)

    def ppe(ax):
        for name in sorted({n for r in s.rows for n in r.get("ppe_iterations", {})}):
            its = np.array([r.get("ppe_iterations", {}).get(name, -1) for r in s.rows], float)
            ax.plot(x, np.where(its >= 0, its, np.nan), "o-", ms=4, label=name)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("PPE iterations")
        ax.legend()

    def particles(ax):
        ax.plot(x, _column(s, "n_particles"), "o-", ms=4)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("particles N")

    figures = [("kappa", kappa, 1), ("lambda", lambdas, 2)]
    if any("ppe_iterations" in r for r in s.rows):
        figures.append(("ppe", ppe, 1))
    if len({r["n_particles"] for r in s.rows}) > 1:
        figures.append(("n", particles, 1))
    return figures


def write_series_plots(path: str) -> list[str]:
    """The PNG figures of the series file ``path``, beside it (``STEM-kappa.png``,
    ``STEM-lambda.png``, ``STEM-ppe.png`` with preconditioners, ``STEM-n.png`` when N varies);
    the paths written (none for a series with no finished snapshot)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import _STYLE, save_figure

    s = read_series(path)
    if not s.rows:
        return []
    stem, written = os.path.splitext(path)[0], []
    with plt.rc_context(_STYLE):
        for name, draw, panels in _figures(s):
            fig, axes = plt.subplots(panels, 1, sharex=True, squeeze=False,
                                     figsize=(6.4, 4.2 if panels == 1 else 6.0))
            panel = axes[0, 0] if panels == 1 else axes[:, 0]
            written.append(save_figure(fig, lambda: draw(panel), f"{s.case_name}: {len(s.rows)} of {s.n_snapshots} "
                                       "snapshots", f"{stem}-{name}.png"))
    return written


# -- the report --------------------------------------------------------------------------------


def _table(header: list, rows: list) -> str:
    line = lambda cells: "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"  # noqa: E731
    return "\n".join([line(header), line(["---"] * len(header))] + [line(r) for r in rows]) + "\n"


def series_report_text(s: Series, results_name: str, figures=()) -> str:
    """The report of a ``Series`` as Markdown: the summary, the snapshots, the failures, the figures."""
    parts = [f"# {s.case_name}: a series of {s.n_snapshots} snapshots\n",
             f"sph_slepc {__version__} (PETSc {s.versions.get('petsc', '?')}, SLEPc {s.versions.get('slepc', '?')}) "
             f"on {s.mpi_size} rank(s); results in `{results_name}`. Snapshots `{s.pattern}`, ordered "
             f"{s.ordering_text}.\n"]
    rows = s.rows
    timed = bool(rows) and all(np.isfinite(r["time"]) for r in rows)
    if rows:
        kappa = _column(s, "condition_number")
        top, low = rows[int(np.nanargmax(kappa))], rows[int(np.nanargmin(kappa))]
        where = lambda r: f"`{r['source']}`" + (f", t = {_g(r['time'], 6)}" if timed else f", snapshot {r['index']}")  # noqa: E731
        n = _column(s, "n_particles")
        summary = [
            ["snapshots done", f"{len(rows)} of {s.n_snapshots}" + (f" ({len(s.failed)} failed)" if s.failed else "")],
            ["κ range", f"{_g(kappa.min(), 8)} … {_g(kappa.max(), 8)} (max/min {_g(kappa.max() / kappa.min(), 4)})"],
            ["κ largest", f"{_g(top['condition_number'], 10)} at {where(top)}"],
            ["κ smallest", f"{_g(low['condition_number'], 10)} at {where(low)}"],
            ["κ median", _g(np.median(kappa), 10)],
            ["κ relative error estimate, largest", _g(_largest(_column(s, 'condition_number_error_estimate')), 2)],
            ["λ_min range", f"{_g(np.nanmin(_column(s, 'lambda_min')), 8)} … {_g(np.nanmax(_column(s, 'lambda_min')), 8)}"],
            ["λ_max range", f"{_g(np.nanmin(_column(s, 'lambda_max')), 8)} … {_g(np.nanmax(_column(s, 'lambda_max')), 8)}"],
            ["particles N", f"{int(n.min())}" if n.min() == n.max() else f"{int(n.min())} … {int(n.max())} (varies)"],
            ["warm-started", f"{sum(bool(r['warm_started']) for r in rows)} of {len(rows)}"],
            ["seconds (all snapshots, eigen-solves)", f"{_g(sum(_column(s, 'seconds')), 4)}, "
                                                       f"{_g(np.nansum(_column(s, 'eigen_seconds')), 4)}"],
        ]
        parts += ["## Summary\n", _table(["quantity", "value"], summary)]
        names = sorted({name for r in rows for name in r.get("ppe_iterations", {})})
        header = ["#", "t" if timed else "index", "file", "N", "κ", "rel. err.", "λ_min", "λ_max", "s", "warm",
                  "detached"]
        header += [f"PPE its {name}" for name in names]
        body = []
        for r in rows:
            cells = [r["index"], _g(r["time"], 6) if timed else r["index"], f"`{os.path.basename(r['source'])}`",
                     r["n_particles"], _g(r["condition_number"], 10), _g(r["condition_number_error_estimate"], 2),
                     _g(r["lambda_min"], 10), _g(r["lambda_max"], 10), _g(r["seconds"], 3),
                     ("no", "yes", "yes, 2")[min(int(r["warm_started"]), 2)]
                     + ("; λ_max: top two" if r.get("lambda_max_reduced") else ""),
                     f"{int(r['n_detached'])} (κ ≥ {_g(r['kappa_lower_bound'], 3)})" if r.get("n_detached") else "—"]
            cells += [r.get("ppe_iterations", {}).get(name, "—") for name in names]
            body.append(cells)
        parts += ["## Snapshots\n", _table(header, body)]
    else:
        parts.append("No snapshot finished.\n")
    if s.failed:
        parts += ["## Failed snapshots\n", _table(["#", "file", "what", "reason"], [
            [x["index"], f"`{os.path.basename(x['source'])}`", x["kind"], x["reason"]] for x in s.failed])]
    if figures:
        parts += ["## Figures\n", "\n".join(f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in figures) + "\n"]
    return "\n".join(parts)


def write_series_report(path: str, figures=()) -> str:
    """Write ``STEM.md`` beside the series file ``path`` (atomically); return its path."""
    text = series_report_text(read_series(path), os.path.basename(path), figures)
    out = os.path.splitext(path)[0] + ".md"
    with replacing(out) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return out
