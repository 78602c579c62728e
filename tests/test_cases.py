"""Every shipped case runs, at a tiny size, and agrees with a dense eigensolve of the same
particle set assembled independently (and with the exact theory where it applies)."""
import glob
import os

import numpy as np
import pytest
import yaml
from conftest import brute_force_operator

from sph_slepc.config import check_particles, load_case
from sph_slepc.particles import is_sequence

_ROOT = os.path.join(os.path.dirname(__file__), "..", "cases")
_BENCHMARK_CASES = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "cases")


def _is_series(path: str) -> bool:
    """A case whose particles.path names a sequence of snapshots (``series`` runs it: tests/test_series.py,
    tests/test_real_runs.py and the paper study's test)."""
    p = yaml.safe_load(open(path)).get("particles", {})
    return p.get("kind") == "file" and is_sequence(os.path.join(os.path.dirname(path), p["path"]))


#: every shipped case once (``cases/cartesian-2d-n10.yaml`` links to the paper's), and the
#: benchmarks' case files; not the series cases (a glob over a run folder of snapshots:
#: tests/test_real_runs.py runs each on a snapshot's corner)
CASES = sorted({os.path.realpath(p) for root in (_ROOT, _BENCHMARK_CASES)
                for p in glob.glob(os.path.join(root, "**", "*.yaml"), recursive=True)
                if not _is_series(p)})
TINY_N = {1: 24, 2: 9, 3: 5}


def test_cases_are_shipped():
    assert len(CASES) >= 8


@pytest.mark.parametrize("path", CASES, ids=lambda p: os.path.relpath(p, os.path.realpath(os.path.join(_ROOT, ".."))))
def test_shipped_case_at_tiny_size(path, tmp_path, comm):
    from sph_slepc.pipeline import run_case
    from sph_slepc.output.results import read_results, write_results

    data = yaml.safe_load(open(path))
    case0 = load_case(path)  # the shipped file itself is valid
    p = data["particles"]
    if p["kind"] in ("lattice", "taylor-green"):
        p["n"] = min(p["n"], TINY_N[p.get("dim", 2)])
    elif p["kind"] == "shifted":
        p["n"] = min(p["n"], max(TINY_N[p["dim"]], 8))  # the shifting kernel needs n > 5.2
    else:
        for key in ("path", "positions", "null_space_file"):
            if p.get(key):
                p[key] = os.path.join(os.path.dirname(os.path.abspath(path)), p[key])
        if p["kind"] == "file" and p["path"].endswith(".hdf5") and (p.get("walls") or not p.get("box")
                                                                      or _count(p["path"]) > TINY_FILE):
            if p.get("box") and not p.get("walls"):
                del p["box"]  # a corner of a periodic set is not periodic: a free surface
            _corner(p, tmp_path / "corner.hdf5", TINY_N[p["dim"]])
    data["output"] = {**data.get("output", {}), "file": str(tmp_path / "r.h5"), "plots": False}
    data["solve"] = {**data.get("solve", {}), "spectrum": "full"}
    tiny = tmp_path / "tiny.yaml"
    tiny.write_text(yaml.safe_dump(data))
    case = load_case(str(tiny))
    check_particles(case)
    assert case.kernel == case0.kernel and case.solve.tol == case0.solve.tol
    res = run_case(case, comm, quiet=True)
    matrix, surface = brute_force_operator(case)
    if not res.symmetric:  # extrapolated walls: by magnitude, and the singular values
        _check_nonsymmetric(res, matrix)
        return
    dense = np.linalg.eigvalsh(matrix)
    first = 0 if surface is not None else 1  # Dirichlet: no constant mode
    assert res.lambda_min == pytest.approx(dense[first], rel=1e-8)
    assert res.lambda_max == pytest.approx(dense[-1], rel=1e-8)
    np.testing.assert_allclose(res.eigenvalues, dense, atol=1e-9 * dense[-1])
    for name, exact in (("lambda_min", dense[first]), ("lambda_max", dense[-1])):
        s = res.solves[name]  # the error asked for is delivered, and its estimate is honest
        error = abs(s["value"] / exact - 1)
        assert error <= s["tol"] and error <= max(s["relative_error_estimate"], 1e-13), (name, s)
    if case.particles.is_perfect_periodic_lattice:
        assert res.theory["condition_number_exact"] == pytest.approx(res.condition_number, rel=1e-8)
    if comm.rank == 0:
        write_results(res, case.output.file)
        back = read_results(case.output.file)
        assert back["condition_number"] == res.condition_number
        assert back["case"] == tiny.read_text()
    comm.Barrier()


#: A periodic PySPH file with more particles is run as its corner (``_corner``), without its box.
TINY_FILE = 2000


def _count(path: str) -> int:
    import h5py

    with h5py.File(path, "r") as f:
        return max(len(g["arrays"]["x"]) for g in f["particles"].values())


def _corner(p: dict, out, n: int) -> None:
    """A PySPH snapshot without a periodic box at tiny size: in every array the particles with all
    coordinates below n δr (the corner at the origin, its wall particles beyond x = 0 and y = 0
    included); walls on the corner's lower faces only (the cut faces are free surfaces)."""
    import h5py

    with h5py.File(p["path"], "r") as src, h5py.File(out, "w") as dst:
        if "solver_data" in src:
            src.copy("solver_data", dst)
        for name, group in src["particles"].items():
            arrays = group["arrays"]
            keep = np.ones(len(arrays["x"]), dtype=bool)
            for axis in "xyz"[: p["dim"]]:
                keep &= arrays[axis][()] < n * p["spacing"]
            copy = dst.create_group(f"particles/{name}/arrays")
            for prop, data in arrays.items():
                values = data[()]
                copy.create_dataset(prop, data=values[keep] if values.shape == keep.shape else values)
                copy[prop].attrs.update(data.attrs)
    p["path"] = str(out)
    if p.get("walls"):
        p["walls"]["sides"] = ["x-", "y-", "z-"][: p["dim"]]


def _check_nonsymmetric(res, matrix):
    magnitude = np.sort(np.abs(np.linalg.eigvals(matrix)))
    sv = np.linalg.svd(matrix, compute_uv=False)
    first = 0 if magnitude[0] > 1e-10 * magnitude[-1] else 1
    assert res.condition_number == pytest.approx(magnitude[-1] / magnitude[first], rel=1e-7)
    assert res.condition_number_2 == pytest.approx(sv[0] / sv[-1 - first], rel=1e-7)
    np.testing.assert_allclose(np.sort(np.abs(res.eigenvalues)), magnitude, atol=1e-9 * magnitude[-1])
