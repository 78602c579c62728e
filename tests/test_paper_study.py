"""The paper's study: one command runs every set of cases/paper/, writes their results, reports
and the overlays, and paper-study.md, whose numbers are those of the results files; the
verdicts follow the criteria they state."""
import os

import numpy as np
import pytest

from sph_slepc.studies import paper

CASES = os.path.join(os.path.dirname(__file__), "..", "cases", "paper")


def test_quick_study_writes_everything_from_the_results_files(tmp_path_factory, comm):
    from sph_slepc.output.results import read_results

    output = str(tmp_path_factory.mktemp(f"paper{comm.rank}"))
    output = comm.bcast(output, root=0)
    path = paper.run_study(comm, CASES, output, quick=True, log=lambda *_: None)
    if comm.rank != 0:
        assert path is None
        return
    text = open(path, encoding="utf-8").read()
    paths = paper.case_paths(CASES)
    names = [os.path.splitext(os.path.basename(p))[0] for p in paths if not paper._is_series(p)]
    series = [os.path.splitext(os.path.basename(p))[0] for p in paths if paper._is_series(p)]
    assert series == [paper.MOVING_SURFACE]
    assert "--quick" in text
    for name in names:
        r = read_results(os.path.join(output, f"{name}.h5"))
        row = next(line for line in text.splitlines() if line.startswith(f"| [{r['case_name']}]("))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert float(cells[5]) == pytest.approx(r["condition_number"], rel=1e-7)
        assert os.path.exists(os.path.join(output, f"{name}.md"))
    for stem, _, _ in paper.FIGURES:
        for kind in ("spectra", "distribution"):
            figure = f"{stem}-{kind}.png"
            if os.path.exists(os.path.join(output, figure)):
                assert f"]({figure})" in text
        assert os.path.exists(os.path.join(output, f"{stem}-distribution.png"))
    statements = [line for line in text.splitlines() if line.startswith(("| §4", "| conclusion"))]
    assert len(statements) == 8 and all("**" in line for line in statements)
    from sph_slepc.output.series import read_series

    rows = read_series(os.path.join(output, f"{paper.MOVING_SURFACE}.h5")).rows
    moving = next(line for line in statements if line.startswith("| conclusion (open)"))
    kappa = [r["condition_number"] for r in rows]
    assert f"× {max(kappa) / min(kappa):.2f}" in moving and "**answered: " in moving


def _run(kappa, lam_min=1.0, lam_max=None, eigenvalues=None, periodic=True):
    lam_max = kappa * lam_min if lam_max is None else lam_max
    r = {"condition_number": kappa, "lambda_min": lam_min, "lambda_max": lam_max, "periodic": periodic, "spectrum": {}}
    if eigenvalues is not None:
        r["spectrum"]["eigenvalues"] = np.asarray(eigenvalues, dtype=float)
    return r


def test_verdicts_follow_their_criteria():
    runs = {"cartesian-2d-n39": _run(66.0), "disordered-2d-n39": _run(66.0 * (1 + 0.9 * paper.BARELY)),
            "shifted-2d-n39": _run(66.5)}
    assert paper.disorder_and_kappa(runs).verdict == "agrees"
    runs["taylor-green-2d-n101"], runs["cartesian-2d-n101"] = _run(662.0), _run(440.5)
    assert paper.disorder_and_kappa(runs).verdict == "partly"
    cart = np.r_[0.0, np.linspace(0.1, 1.0, 99)]
    runs = {"cartesian-2d-n39": _run(10.0, 0.1, 1.0, cart),
            "disordered-2d-n39": _run(10.2, 0.1, 1.02, np.r_[cart[:-2], 1.01, 1.02]),
            "shifted-2d-n39": _run(10.0, 0.1, 1.0, cart)}
    assert paper.top_peak(runs).verdict == "partly"  # a peak beyond the top for one set, none for the other
    free = {"cartesian-2d-n39": _run(66.0, 0.0257, 1.7015), "free-surface-2d-n39": _run(268.4, 0.00634, 1.7015)}
    finding = paper.free_surface_extremes(free)
    assert finding.verdict == "does not agree" and "λ_min × 0.247" in finding.measured
    walled = {"walls-mirror-2d-n39": _run(262.9), "free-surface-2d-n39": _run(268.4),
              "walls-extrapolated-2d-n39": _run(258.8)}
    assert paper.walls(walled).verdict == "answered: not significant"
    walled["walls-unknowns-2d-n39"] = _run(388.2)  # the wall layers are unknowns too: a larger box
    finding = paper.walls(walled)
    assert finding.verdict == "answered: partly significant" and "walls-unknowns-2d-n39 against" in finding.measured


def test_kappa_grows_as_n_squared_in_every_dimension_and_kernel():
    finding = paper.kappa_scaling(quick=False)
    assert finding.verdict == "agrees", finding.measured


def test_a_folder_without_cases_is_one_line(tmp_path, capsys):
    assert paper.main(["--cases", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cases" in err[0] and str(tmp_path) in err[0]


def test_real_sets_decide_and_stand_ins_are_labelled():
    """With a real ISPH set run, the verdict is the real sets' (the stand-ins are shown, labelled,
    not judged); without, the stand-ins' as before."""
    runs = {"cartesian-2d-n101": _run(440.5), "taylor-green-2d-n101": _run(662.0),
            "taylor-green-sisph-own-volumes-2d-n101": _run(452.4)}
    finding = paper.disorder_and_kappa(runs)
    assert finding.verdict == "agrees"  # +2.7 %: the stand-in's +50 % is not judged
    assert "stand-ins, not ISPH output (not judged): taylor-green-2d-n101 (stand-in" in finding.measured
    runs["taylor-green-sisph-2d-n101"] = _run(614.5)  # the paper's volume δr² on the same run: +39 %
    assert paper.disorder_and_kappa(runs).verdict == "partly"
    del runs["taylor-green-sisph-2d-n101"], runs["taylor-green-sisph-own-volumes-2d-n101"]
    assert paper.disorder_and_kappa(runs).verdict == "does not agree"


def test_the_moving_free_surface_is_judged_by_the_change_of_kappa_along_the_run():
    rows = [{"time": t, "condition_number": k, "n_surface": 100, "condition_number_error_estimate": 1e-11}
            for t, k in ((0.0, 855.9), (0.4, 1108.2), (1.25, 255.3))]
    finding = paper.moving_free_surface({paper.MOVING_SURFACE: {"series": rows}})
    assert finding.verdict == "answered: significant" and "× 4.34" in finding.measured and "(t = 1.25)" in finding.measured
    flat = [dict(r, condition_number=500.0 + r["time"]) for r in rows]
    assert paper.moving_free_surface({paper.MOVING_SURFACE: {"series": flat}}).verdict == "answered: not significant"
    assert paper.moving_free_surface({}).verdict == "not measured"
