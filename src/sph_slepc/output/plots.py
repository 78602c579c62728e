"""PNG figures of a results file (layout: docs/results-file.md), in the paper's style.

``write_plots(path)`` writes, beside ``path`` and when the data are there:

- ``STEM-spectrum.png``: the sorted eigenvalues against their index, the exact ones (20)
  overlaid, λ_min and λ_max marked;
- ``STEM-distribution.png``: the distinct non-zero eigenvalues with bars of their multiplicity,
  numerical, exact (20) and approximate (29) (a histogram instead when the spectrum has no
  multiplicities);
- ``STEM-F2.png`` (perfect periodic lattices, full spectrum): the paper's σ²λ against
  K* = σ|k|, exact (20) and numerical, over the curve F2 (25), its small-K* forms (32), (46)
  and F∞;
- ``STEM-density.png``: the spectral density (KPM), over a normalised histogram of the full
  spectrum when both are in the file;
- ``STEM-summary.png``: a table of λ_min, λ_max and κ, numerical and theoretical.

Eigenvalues are shown as δr² λ (units of 1/δr²), and as σ²λ over F2.
"""
from __future__ import annotations

import os

import numpy as np

from .results import read_results, replacing

#: Eigenvalues within this fraction of the largest one are equal (multiplicities) or zero.
_SAME = 1e-8
#: Above this many eigenvalues the index plot draws a line instead of markers.
_MARKERS_MAX = 400
_STYLE = {
    "figure.figsize": (6.4, 4.2), "figure.dpi": 150, "savefig.dpi": 150,
    "font.size": 11, "axes.labelsize": 12, "axes.titlesize": 11, "legend.fontsize": 10,
    "axes.grid": True, "grid.alpha": 0.3, "legend.framealpha": 0.9,
}
_LAMBDA = r"$\delta r^2\,\lambda$"


def write_plots(results_path: str) -> list[str]:
    """Write the figures of ``results_path`` beside it; return the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = read_results(results_path)
    stem = os.path.splitext(results_path)[0]
    written = []
    with plt.rc_context(_STYLE):
        for name, draw in _figures(r):
            fig, ax = plt.subplots()
            written.append(save_figure(fig, lambda: draw(ax), _header(r), f"{stem}-{name}.png"))
    return written


def save_figure(fig, draw, title: str, path: str) -> str:
    """``draw()`` on ``fig``, its title, and the PNG written atomically to ``path`` (returned);
    the figure is closed whatever happens."""
    import matplotlib.pyplot as plt

    try:
        draw()
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        with replacing(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return path


def _complex_plane(eig: np.ndarray, scale: float, r: dict):
    """The eigenvalues of a non-symmetric operator in the complex plane (δr² λ)."""
    def draw(ax):
        ax.plot(scale * eig.real, scale * eig.imag, ".", ms=3, label=f"{len(eig)} eigenvalues")
        ax.set_xlabel(r"$\delta r^2\,\mathrm{Re}\,\lambda$")
        ax.set_ylabel(r"$\delta r^2\,\mathrm{Im}\,\lambda$")
        ax.set_title(f"non-symmetric operator ({r.get('operator', '')}): κ_eig = {r.get('condition_number', np.nan):.5g}, "
                     f"κ₂ = {r.get('condition_number_2', np.nan):.5g}", fontsize=9)
        ax.legend()
    return draw


def _figures(r: dict) -> list:
    """``[(kind, draw(ax)), ...]``: the figures the results dict ``r`` has the data for."""
    dr = float(r.get("spacing", 1.0))
    scale = dr**2  # λ -> δr² λ
    spectrum = r.get("spectrum", {})
    if np.iscomplexobj(spectrum.get("eigenvalues")) or not r.get("symmetric", True):
        eig = spectrum.get("eigenvalues")
        return [] if eig is None else [("spectrum", _complex_plane(np.asarray(eig, dtype=complex), scale, r))]
    theory = r.get("theory", {})
    eig = _scaled(spectrum.get("eigenvalues"), scale)
    exact = _scaled(theory.get("eigenvalues_exact"), scale)
    approx = _scaled(theory.get("eigenvalues_eq29"), scale)
    extremes = scale * np.array([r.get("lambda_min", np.nan), r.get("lambda_max", np.nan)], dtype=float)
    has_spectrum = eig is not None and _nonzero(eig).size > 0
    if has_spectrum:  # the spectrum's own extremes where SLEPc gave none
        extremes = np.where(np.isfinite(extremes), extremes, (_nonzero(eig)[0], eig[-1]))

    figures = []
    if has_spectrum:
        figures.append(("spectrum", lambda ax: _spectrum(ax, eig, exact, extremes)))
        figures.append(("distribution", lambda ax: _distribution(ax, eig, exact, approx)))
    f2 = _f2_data(r)
    if f2 is not None:
        figures.append(("F2", lambda ax: _f2(ax, f2, float(r["F_inf"]))))
    if "density" in spectrum:
        figures.append(("density", lambda ax: _density(ax, spectrum["density"], eig, scale, extremes)))
    if "lambda_min" in r and "lambda_max" in r:
        figures.append(("summary", lambda ax: _summary(ax, r, theory, dr, extremes)))
    return figures


def _scaled(values, scale: float):
    return None if values is None else np.sort(np.asarray(values, dtype=float)) * scale


def _header(r: dict) -> str:
    """One line naming the case: name, N, d, kernel, h/δr, boundaries, operator."""
    bits = [str(r.get("case_name", "")), f"N = {r.get('n_particles', '?')}", f"d = {r.get('dim', '?')}",
            str(r.get("kernel", "")), f"h/δr = {r.get('h_over_dr', float('nan')):g}"]
    if "periodic" in r:
        bits.append("periodic" if r["periodic"] else f"free surface ({r.get('free_surface', 'neumann')})")
    if r.get("operator") == "pinned":
        bits.append("pinned")
    return ", ".join(b for b in bits if b)


def _nonzero(values: np.ndarray) -> np.ndarray:
    """A sorted spectrum without its null space (eigenvalues ≤ ``_SAME`` times the largest)."""
    return values[values > _SAME * values[-1]]


def _bins(values: np.ndarray) -> np.ndarray:
    return np.histogram_bin_edges(values, bins=int(np.clip(2 * np.sqrt(len(values)), 20, 100)))


def _distinct(values: np.ndarray):
    """The groups of ``theory.distinct_values`` of a sorted array (equal within ``_SAME`` of the
    largest): each group's mean (the marker's place) and its multiplicity."""
    from ..theory import distinct_values

    tol = _SAME * max(abs(values[-1]), abs(values[0]), 1e-300)
    _, counts = distinct_values(values, rtol=0.0, atol=tol)
    starts = np.cumsum(counts) - counts
    return np.add.reduceat(values, starts) / counts, counts


def _spectrum(ax, eig, exact, extremes):
    index = np.arange(len(eig))
    style = dict(ls="none", marker="o", ms=3) if len(eig) <= _MARKERS_MAX else dict(lw=1.5)
    ax.plot(index, eig, color="C0", label="numerical", **style)
    if exact is not None:
        exact_style = dict(ls="none", marker="x", ms=5) if len(exact) <= _MARKERS_MAX else dict(ls="--", lw=1)
        ax.plot(np.arange(len(exact)), exact, color="C1", label="exact, Eq. (20)", **exact_style)
    for value, name, colour in zip(extremes, ("min", "max"), ("C2", "C3")):
        if np.isfinite(value):
            ax.axhline(value, color=colour, ls=":", lw=1.2,
                       label=rf"$\delta r^2\lambda_{{\rm {name}}}$ = {value:.6g}")
    ax.set_xlabel("eigenvalue index (ascending)")
    ax.set_ylabel(_LAMBDA)
    ax.set_xlim(-0.01 * len(eig), 1.01 * len(eig))
    ax.legend(loc="lower right")


#: The distribution's series (numerical, exact (20), approximate (29)): markers at the
#: multiplicities (bars for the first), or histograms.
_MARKERS = (dict(marker="o", ms=5), dict(marker="o", ms=9, mfc="none"), dict(marker="s", ms=6, mfc="none", mew=1.2))
_HISTOGRAMS = (dict(histtype="stepfilled", alpha=0.6), dict(histtype="step"), dict(histtype="step", ls="--"))


def _distribution(ax, eig, exact, approx):
    """Bars of multiplicity at the distinct non-zero eigenvalues (the paper's style), or a
    histogram when (nearly) all eigenvalues are simple."""
    named = ((eig, "numerical"), (exact, "exact, Eq. (20)"), (approx, "approx. Eq. (29)"))
    series = [(_nonzero(v), label, f"C{i}") for i, (v, label) in enumerate(named) if v is not None]
    if len(_distinct(series[0][0])[0]) <= len(series[0][0]) // 2:
        for i, ((v, label, colour), style) in enumerate(zip(series, _MARKERS)):
            values, counts = _distinct(v)
            if i == 0:
                ax.vlines(values, 0, counts, color=colour, lw=2.0 if len(values) <= 60 else 1.0)
            ax.plot(values, counts, ls="none", color=colour, label=f"{label}: {len(values)} distinct values", **style)
        ax.set_ylabel("multiplicity")
        ax.set_ylim(0, 1.1 * ax.get_ylim()[1])
    else:
        bins = _bins(series[0][0])
        for (v, label, colour), style in zip(series, _HISTOGRAMS):
            ax.hist(v, bins=bins, color=colour, lw=1.5, label=label, **style)
        ax.set_ylabel("number of eigenvalues")
    ax.set_xlabel(f"{_LAMBDA} (non-zero eigenvalues)")
    ax.legend(loc="upper left")


def _f2_data(r: dict) -> dict | None:
    """The data of ``STEM-F2.png`` from a results dict, or None without ``theory/wave_numbers``:
    ``Kstar`` = σ|k| and ``exact`` = σ²λ of the exact modes (20) (ascending), ``numerical`` = σ²λ
    of the sorted numerical spectrum, paired with the exact one by order (None unless of the same
    length), and Eq. (25) ``F2`` on ``grid``, a fine K* grid from 0 to a bit past the largest K*
    that holds every mode's K* (so the curve is exact there)."""
    theory = r.get("theory", {})
    if "wave_numbers" not in theory:
        return None
    from ..kernels import make_kernel
    from ..theory import F2

    sigma = float(r["sigma"])
    kstar = sigma * np.asarray(theory["wave_numbers"], dtype=float)
    exact = sigma**2 * np.asarray(theory["eigenvalues_exact"], dtype=float)
    numerical = _scaled(r.get("spectrum", {}).get("eigenvalues"), sigma**2)
    grid = np.union1d(np.linspace(0.0, 1.05 * kstar.max(), 501), kstar)
    kernel = make_kernel(r["kernel"], r["dim"], r["h_over_dr"], r["spacing"])
    return {"Kstar": kstar, "exact": exact, "grid": grid, "F2": F2(kernel, grid),
            "numerical": numerical if numerical is not None and len(numerical) == len(exact) else None}


def _f2(ax, data, f_inf):
    """σ²λ against K* = σ|k| over F2 (25), K*² (32), K*² − K*⁴/4 (46) and F∞ (the paper's §4.1)."""
    from ..theory import F2_eq32, F2_eq46

    grid = data["grid"]
    ax.plot(grid, data["F2"], color="k", lw=1.6, label=r"$F_2(K^*)$, Eq. (25)")
    ax.plot(grid, F2_eq32(grid), color="C2", ls="--", lw=1.2, label=r"$K^{*2}$, Eq. (32)")
    ax.plot(grid, F2_eq46(grid), color="C4", ls="-.", lw=1.2, label=r"$K^{*2} - K^{*4}/4$, Eq. (46)")
    ax.axhline(f_inf, color="C3", ls=":", lw=1.4, label=rf"$F_\infty$ = {f_inf:.5g}")
    ax.plot(data["Kstar"], data["exact"], ls="none", marker="o", ms=7, mfc="none", color="C1",
            clip_on=False, label="exact, Eq. (20)")
    if data["numerical"] is not None:
        ax.plot(data["Kstar"], data["numerical"], ls="none", marker=".", ms=4, color="C0", clip_on=False,
                label="numerical")
    ax.set_xlim(0.0, grid[-1])
    ax.set_ylim(0.0, 1.12 * max(f_inf, data["F2"].max()))
    ax.set_xlabel(r"$K^* = \sigma K$")
    ax.set_ylabel(r"$\sigma^2\lambda$")
    ax.legend(loc="lower right")


def _density(ax, density, eig, scale, extremes):
    if eig is not None:  # normalised like the density: ∫ = (N − null) / N
        nonzero = _nonzero(eig)
        counts, edges = np.histogram(nonzero, bins=_bins(nonzero))
        ax.stairs(counts / (len(eig) * np.diff(edges)), edges, fill=True, color="C0", alpha=0.35,
                  label="full spectrum (histogram)")
    ax.plot(scale * density["x"], density["density"] / scale, color="C1", lw=1.8, label="density (KPM)")
    for value, name, colour in zip(extremes, ("min", "max"), ("C2", "C3")):
        if np.isfinite(value):
            ax.axvline(value, color=colour, ls=":", lw=1.2, label=rf"$\delta r^2\lambda_{{\rm {name}}}$ = {value:.6g}")
    ax.set_xlabel(_LAMBDA)
    ax.set_ylabel(r"spectral density $\rho$")
    ax.legend(loc="upper left")


_COLUMNS = (("exact (20)", "_exact"), ("(30)–(31)", "_eq30_31"), ("(36)", "_eq36"), ("(48)", "_eq48"))
_ROWS = ((r"$\delta r^2\lambda_{\rm min}$", "lambda_min", 2), (r"$\delta r^2\lambda_{\rm max}$", "lambda_max", 2),
         (r"$\kappa$", "condition_number", 0))


def _summary(ax, r, theory, dr, extremes):
    """A table of λ_min, λ_max, κ: numerical (SLEPc, else the full spectrum), exact (20) and the
    approximations (30)-(31), (36), (48) of the ``theory`` group; columns without any value are
    left out."""
    numerical = [*extremes, extremes[1] / extremes[0]]
    table = np.array([[numerical[i]] + [dr**power * float(theory.get(key + suffix, np.nan)) for _, suffix in _COLUMNS]
                      for i, (_, key, power) in enumerate(_ROWS)])
    labels = ["numerical"] + [label for label, _ in _COLUMNS]
    keep = [0] + [j for j in range(1, len(labels)) if np.isfinite(table[:, j]).any()]
    table, labels = table[:, keep], [labels[j] for j in keep]
    cells = [[f"{v:.8g}" if np.isfinite(v) else "—" for v in row] for row in table]
    if labels[1:2] == ["exact (20)"]:  # the numerical value's relative error
        labels.append("num./exact − 1")
        for text, row in zip(cells, table):
            error = row[0] / row[1] - 1
            text.append(f"{error:+.1e}" if np.isfinite(error) else "—")
    ax.axis("off")
    t = ax.table(cellText=cells, rowLabels=[label for label, _, _ in _ROWS], colLabels=labels,
                 cellLoc="center", bbox=(0.15, 0.0, 0.85, 0.9))
    t.auto_set_font_size(False)
    t.set_fontsize(11)
    ax.set_title(f"extreme eigenvalues and condition number\n"
                 f"(σ/δr = {r.get('sigma', np.nan) / dr:.5g}, F∞ = {r.get('F_inf', np.nan):.5g})")
    ax.figure.set_size_inches(max(5.0, 1.5 * (len(labels) + 1)), 2.8)
