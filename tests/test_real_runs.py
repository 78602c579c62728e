"""The real PySPH runs committed in cases/data/series/ (data/make_pysph_series.py) and the samples
shaped like DualSPHysics' and SPHinXsys' output made from the dam break: every file is read by
the package's readers, in PySPH's own layout with its provenance; and one tiny single run per
run folder, a corner of a snapshot, against a dense eigensolve of the same set assembled
independently (conftest ``brute_force_operator``)."""
import glob
import json
import os

import h5py
import numpy as np
import pytest
import yaml
from conftest import brute_force_operator

from sph_slepc.config import check_particles, load_case
from sph_slepc.particles import FileParticles
from sph_slepc.particles.readers import read_legacy_polydata, read_raw, read_vtp

ROOT = os.path.join(os.path.dirname(__file__), "..")
SERIES = os.path.join(ROOT, "cases", "data", "series")
SERIES_CASES = os.path.join(ROOT, "cases", "series")
RUNS = ("taylor-green-sisph-2d-n101", "taylor-green-sisph-2d-n101-steps", "taylor-green-sisph-perturbed-2d-n101-steps",
        "taylor-green-wcsph-2d-n101", "cavity-tvf-2d-n39", "dam-break-sisph-2d")
#: runs kept at consecutive steps (an output every step, from a later time on, without p)
STEPS = ("taylor-green-sisph-2d-n101-steps", "taylor-green-sisph-perturbed-2d-n101-steps")
WALL_ARRAY = {"cavity-tvf-2d-n39": "solid", "dam-break-sisph-2d": "boundary"}
FLUID_PROPS = {"x", "y", "m", "rho", "h", "gid", "p"}
WALL_PROPS = {"x", "y", "m", "rho", "h", "gid"}
PROVENANCE = ("command", "versions", "parameters", "date", "seconds", "script", "output", "t", "count")


def _files(run: str) -> list:
    return sorted(glob.glob(os.path.join(SERIES, run, "*.hdf5")))


def test_every_run_is_committed_within_the_budget():
    assert all(len(_files(run)) >= 3 for run in RUNS)
    size = sum(os.path.getsize(f) for f in glob.glob(os.path.join(SERIES, "**", "*"), recursive=True) if os.path.isfile(f))
    assert size <= 7.5 * 2**20, size


@pytest.mark.parametrize("run", RUNS)
def test_snapshots_read_as_pysph_output_with_provenance(run):
    files = _files(run)
    with open(os.path.join(SERIES, run, "PROVENANCE.json")) as fh:
        record = json.load(fh)
    assert [s["file"] for s in record["snapshots"]] == [os.path.basename(f) for f in files]
    times, counts = [], []
    for path in files:
        with h5py.File(path, "r") as f:
            t, count = float(f["solver_data"].attrs["t"]), int(f["solver_data"].attrs["count"])
            assert set(f["solver_data"].attrs) >= {"t", "dt", "count"}
            fluid = f["particles/fluid/arrays"]
            assert set(fluid) == (FLUID_PROPS - {"p"} if run in STEPS else FLUID_PROPS)
            for prop in fluid.values():  # PySPH's own dataset attributes, float64 kept
                assert prop.attrs["stored"] and prop.compression == "gzip" and prop.shuffle
                assert prop.dtype == (np.uint32 if prop.name.endswith("gid") else np.float64)
            if run in WALL_ARRAY:
                assert set(f[f"particles/{WALL_ARRAY[run]}/arrays"]) == WALL_PROPS
            a = f.attrs
            for key in PROVENANCE:
                assert f"provenance_{key}" in a, key
            assert json.loads(a["provenance_versions"])["pysph"] == "1.0b2"
            params = json.loads(a["provenance_parameters"])
            assert {"scheme", "kernel", "hdx", "dt", "tf", "pfreq"} <= set(params)
            assert a["provenance_t"] == t and a["provenance_count"] == count
            assert a["provenance_seconds"] > 0 and a["provenance_command"].startswith("python -c")
            h = fluid["h"][()]
        raw = read_raw(path)
        assert raw.format.startswith("PySPH") and raw.points.shape[0] == len(h)
        np.testing.assert_allclose(h, params["hdx"] * params["dx"], rtol=1e-12)  # one h, the scheme's
        times.append(t)
        counts.append(count)
    if run in STEPS:  # consecutive steps of the run, its last one at tf
        assert np.all(np.diff(counts) == 1)
        np.testing.assert_allclose(np.diff(times), record["parameters"]["dt"], rtol=1e-9)
    else:
        assert times[0] == 0.0
    assert np.all(np.diff(times) > 0) and np.all(np.diff(counts) > 0)
    assert times[-1] == pytest.approx(record["parameters"]["tf"], abs=0.5 * record["parameters"]["dt"])


def test_the_step_series_is_the_same_run_as_the_coarse_one():
    """The SISPH run kept at every step to t = 0.1 and the one kept every 0.1 to t = 0.5 are one
    run (the same command but for tf and the output frequency): their step 82 holds the same
    particles, positions to a unit in the last place."""
    step = os.path.join("particles", "fluid", "arrays")
    with h5py.File(os.path.join(SERIES, "taylor-green-sisph-2d-n101", "taylor_green_00082.hdf5"), "r") as coarse, \
            h5py.File(os.path.join(SERIES, "taylor-green-sisph-2d-n101-steps", "taylor_green_00082.hdf5"), "r") as fine:
        for prop in ("m", "rho", "h", "gid"):
            np.testing.assert_array_equal(coarse[f"{step}/{prop}"][()], fine[f"{step}/{prop}"][()])
        for axis in ("x", "y"):
            np.testing.assert_allclose(coarse[f"{step}/{axis}"][()], fine[f"{step}/{axis}"][()], rtol=0, atol=4e-16)


def _sample(sub: str) -> tuple[list, dict]:
    folder = os.path.join(SERIES, sub)
    with open(os.path.join(folder, "PROVENANCE.json")) as fh:
        record = json.load(fh)
    return [os.path.join(folder, f["file"]) for f in record["files"]], record


def _source(record: dict, k: int) -> dict:
    with h5py.File(os.path.join(SERIES, record["from_run"], record["files"][k]["from"]), "r") as f:
        return {key: f[f"particles/fluid/arrays/{key}"][()] for key in ("x", "y", "m", "rho", "gid")}


def test_dualsphysics_shaped_series_reads_as_partvtk_in_the_xz_plane():
    files, record = _sample("dualsphysics-dam-break-2d")
    assert [os.path.basename(f) for f in files] == ["Part_0000.vtk", "Part_0001.vtk", "Part_0002.vtk"]
    assert "not a DualSPHysics run" in record["what"]
    for k, path in enumerate(files):
        with open(path, "rb") as fh:
            head = fh.read(400)
        assert head.startswith(b"# vtk DataFile Version 3.0\n") and b"BINARY\nDATASET POLYDATA\n" in head
        assert b"make_pysph_series.py" in head.split(b"\n")[1]  # the title says where it came from
        raw = read_legacy_polydata(path)
        src = _source(record, k)
        assert {"Idp", "Rhop", "Mass", "Press", "Type"} <= set(raw.fields)
        np.testing.assert_array_equal(raw.fields["Idp"], np.arange(len(src["x"])))  # the index in PySPH's array
        np.testing.assert_array_equal(raw.fields["Type"], 3)
        np.testing.assert_array_equal(raw.points[:, 1], 0.0)
        np.testing.assert_allclose(raw.points[:, [0, 2]], np.c_[src["x"], src["y"]], rtol=1e-6, atol=1e-7)
        p = FileParticles(path, 2, 0.03, volume_source="m/rho")
        assert p.chosen_axes.names == ("x", "z") and p.n_particles == len(src["x"])
        np.testing.assert_allclose(p.volumes(np.arange(p.n_particles)),
                                   (src["m"] / src["rho"])[p.source_index], rtol=1e-6)
    assert [f["t"] for f in record["files"]] == sorted(f["t"] for f in record["files"])


def test_sphinxsys_shaped_series_reads_as_vtp():
    files, record = _sample("sphinxsys-dam-break-2d")
    assert all(os.path.basename(f).startswith("SPHBody_WaterBody_") for f in files) and len(files) == 3
    assert "not a SPHinXsys run" in record["what"]
    for k, path in enumerate(files):
        raw = read_vtp(path)
        src = _source(record, k)
        assert {"SortedParticle_ID", "OriginalParticle_ID", "Density", "Pressure", "VolumetricMeasure"} <= set(raw.fields)
        np.testing.assert_array_equal(raw.fields["OriginalParticle_ID"], np.arange(len(src["x"])))
        np.testing.assert_allclose(raw.points[:, :2], np.c_[src["x"], src["y"]], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(raw.fields["VolumetricMeasure"], src["m"] / src["rho"], rtol=1e-6)
        p = FileParticles(path, 2, 0.03, volume_source="VolumetricMeasure")
        assert p.n_particles == len(src["x"])


def _corner(case_path: str, snapshot: str, out: str, n: int) -> str:
    """A copy of the series case on one snapshot cut to its corner at the origin: in every array
    the particles with x and y below n δr; no periodic box (the cut faces are free surfaces);
    walls with a box on its lower faces only; the full spectrum."""
    with open(case_path) as fh:
        data = yaml.safe_load(fh)
    p = data["particles"]
    with h5py.File(snapshot, "r") as src, h5py.File(out, "w") as dst:
        src.copy("solver_data", dst)
        for name, group in src["particles"].items():
            arrays = group["arrays"]
            keep = (arrays["x"][()] < n * p["spacing"]) & (arrays["y"][()] < n * p["spacing"])
            for prop, values in arrays.items():
                dst.create_dataset(f"particles/{name}/arrays/{prop}", data=values[()][keep])
                dst[f"particles/{name}/arrays/{prop}"].attrs.update(values.attrs)
    p["path"] = out
    if p.get("walls") and p.get("box"):
        p["walls"]["sides"] = ["x-", "y-"]
    elif p.get("box"):
        del p["box"]
    data["solve"] = {**data.get("solve", {}), "spectrum": "full"}
    data["output"] = {"file": out + ".results.h5", "plots": False}
    path = out + ".yaml"
    with open(path, "w") as fh:
        yaml.safe_dump(data, fh)
    return path


@pytest.mark.parametrize("run", RUNS)
def test_a_corner_of_the_last_snapshot_against_a_dense_eigensolve(run, tmp_path, comm):
    from sph_slepc.pipeline import run_case

    out = str(tmp_path / "corner.hdf5") if comm.rank == 0 else None
    out = comm.bcast(out, root=0)
    if comm.rank == 0:
        path = _corner(os.path.join(SERIES_CASES, run + ".yaml"), _files(run)[-1], out, 9)
    path = comm.bcast(out + ".yaml" if comm.rank == 0 else None, root=0)
    case = load_case(path)
    check_particles(case)
    assert 20 <= case.particles.n_particles <= 200
    res = run_case(case, comm, quiet=True)
    matrix, surface = brute_force_operator(case)
    if not res.symmetric:  # extrapolated walls: by magnitude, and the singular values
        magnitude = np.sort(np.abs(np.linalg.eigvals(matrix)))
        sv = np.linalg.svd(matrix, compute_uv=False)
        first = 0 if magnitude[0] > 1e-10 * magnitude[-1] else 1
        assert res.condition_number == pytest.approx(magnitude[-1] / magnitude[first], rel=1e-7)
        assert res.condition_number_2 == pytest.approx(sv[0] / sv[-1 - first], rel=1e-7)
    else:
        dense = np.linalg.eigvalsh(matrix)
        first = 0 if surface is not None else 1
        assert res.lambda_min == pytest.approx(dense[first], rel=1e-8)
        assert res.lambda_max == pytest.approx(dense[-1], rel=1e-8)
        np.testing.assert_allclose(res.eigenvalues, dense, atol=1e-9 * dense[-1])
    if surface is not None:
        assert 0 < res.n_surface == surface.sum() < case.particles.n_particles
