"""The series command: finding and ordering snapshot files (PySPH HDF5/npz with their t, DualSPHysics
Part_*.vtk, SPHinXsys .vtp by the numbers in their names), the refusals (no file, mixed formats, two
sequences, a sequence in a single run, a 3-D snapshot in a 2-D series, a missing field or array),
and the driver against single runs of each file (run_case on a one-file case: the reference),
its series file read back with h5py, --resume after an interruption, --on-error skip and stop."""
import os

import h5py
import numpy as np
import pytest
import yaml

from particle_files import pysph_properties, write_csv, write_pysph_hdf5, write_pysph_npz, write_vtk_polydata, write_vtp
from sph_slepc.config import CaseError, load_case, series_snapshots
from sph_slepc.particles import ParticleFileError, find_snapshots, is_sequence

#: (name, t, cells a side, particles dropped): written in this order, so the names are not in time order.
SNAPSHOTS = [("snap_0.hdf5", 0.30, 8, 0), ("snap_1.hdf5", 0.10, 9, 0), ("snap_2.hdf5", 0.20, 8, 3),
             ("snap_3.hdf5", 0.05, 10, 0)]


def jittered(n: int, seed: int, drop: int = 0, dim: int = 2) -> np.ndarray:
    """An n^dim cubic lattice of spacing 1 jittered by up to 0.2 a coordinate, its first ``drop`` removed."""
    g = np.random.default_rng(seed)
    x = np.stack(np.meshgrid(*[np.arange(n) + 0.5] * dim, indexing="ij"), -1).reshape(-1, dim)
    return (x + g.uniform(-0.2, 0.2, x.shape))[drop:]


def fluid(x: np.ndarray, seed: int = 0, with_mass: bool = True) -> dict:
    g = np.random.default_rng(100 + seed)
    fields = {"rho": 1000.0 * (1.0 + 0.05 * g.random(len(x)))}
    if with_mass:
        fields["m"] = 1000.0 * np.ones(len(x))
    return {"fluid": pysph_properties(x, fields)}


def write_run(folder, snapshots=SNAPSHOTS) -> None:
    folder.mkdir(exist_ok=True)
    for k, (name, t, n, drop) in enumerate(snapshots):
        write_pysph_hdf5(folder / name, fluid(jittered(n, k, drop), k), t=t)
    (folder / "cavity.info").write_text('{"fname": "cavity"}')
    (folder / "cavity.log").write_text("PySPH log\n")


def series_case(folder, path: str, name: str = "series.yaml", **particles) -> str:
    data = {"name": "run", "particles": {"kind": "file", "path": path, "dim": 2, "spacing": 1.0,
                                         "volumes": "m/rho", **particles},
            "solve": {"tol": 1e-10}, "output": {"plots": True, "report": True}}
    out = folder / name
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(out)


# -- discovery: no PETSc -----------------------------------------------------------------------
def test_a_pysph_folder_and_a_glob_are_ordered_by_the_time_the_files_state(tmp_path):
    write_run(tmp_path / "run")
    for path in (tmp_path / "run", tmp_path / "run" / "*.hdf5", tmp_path / "run" / "*"):
        s = find_snapshots(str(path))
        assert [os.path.basename(f) for f in s.files] == ["snap_3.hdf5", "snap_1.hdf5", "snap_2.hdf5", "snap_0.hdf5"]
        assert s.times == (0.05, 0.10, 0.20, 0.30) and s.ordering == "time"
    assert sorted(os.path.basename(f) for f in find_snapshots(str(tmp_path / "run")).skipped) == \
        ["cavity.info", "cavity.log"]
    npz = tmp_path / "npz"
    npz.mkdir()
    for k, t in enumerate((2.0, 0.5, 1.0)):
        write_pysph_npz(npz / f"out_{k}.npz", fluid(jittered(4, k)), t=t)
    s = find_snapshots(str(npz))
    assert [os.path.basename(f) for f in s.files] == ["out_1.npz", "out_2.npz", "out_0.npz"]
    assert s.times == (0.5, 1.0, 2.0)


def test_dualsphysics_and_sphinxsys_names_are_ordered_by_their_numbers(tmp_path):
    x = jittered(4, 0)
    for k in (3, 0, 10, 2, 1):  # written out of order; 10 after 3 only by number
        write_vtk_polydata(tmp_path / f"Part_{k:04d}.vtk", x, {"Type": np.zeros(len(x))})
        write_vtp(tmp_path / f"SPHBody_Water_{k * 100}.vtp", x, {"Mass": np.ones(len(x))})
        write_csv(tmp_path / f"Part{k}.csv", x, {})
    s = find_snapshots(str(tmp_path / "Part_*.vtk"))
    assert [os.path.basename(f) for f in s.files] == [f"Part_{k:04d}.vtk" for k in (0, 1, 2, 3, 10)]
    assert s.ordering == "name" and all(np.isnan(s.times))
    s = find_snapshots(str(tmp_path / "SPHBody_Water_*.vtp"))
    assert [os.path.basename(f) for f in s.files] == [f"SPHBody_Water_{k}.vtp" for k in (0, 100, 200, 300, 1000)]
    s = find_snapshots(str(tmp_path / "Part*.csv"))
    assert [os.path.basename(f) for f in s.files] == [f"Part{k}.csv" for k in (0, 1, 2, 3, 10)]


def test_one_file_is_a_series_of_one(tmp_path):
    write_run(tmp_path / "run")
    assert not is_sequence(str(tmp_path / "run" / "snap_0.hdf5"))
    s = find_snapshots(str(tmp_path / "run" / "snap_0.hdf5"))
    assert len(s) == 1 and s.times == (0.30,)


def test_no_file_mixed_formats_and_two_sequences_are_one_line_each(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ParticleFileError, match=r"run/\*\.hdf5: the pattern matches no particle file") as no_file:
        find_snapshots(str(tmp_path / "run" / "*.hdf5"), "run/*.hdf5")
    assert no_file.value.key == "path"
    with pytest.raises(ParticleFileError, match=r"empty: the folder matches no particle file"):
        find_snapshots(str(tmp_path / "empty"), "empty")
    mixed = tmp_path / "mixed"
    write_run(mixed, SNAPSHOTS[:2])
    write_vtp(mixed / "snap_9.vtp", jittered(4, 0), {})
    with pytest.raises(ParticleFileError, match=r"mixed: files of mixed formats \(2 HDF5, 1 VTK XML PolyData\)"):
        find_snapshots(str(mixed), "mixed")
    bodies = tmp_path / "bodies"
    bodies.mkdir()
    for body in ("Water", "Wall"):
        for k in (0, 10):
            write_vtp(bodies / f"SPHBody_{body}_{k}.vtp", jittered(4, 0), {})
    with pytest.raises(ParticleFileError, match=r"2 name patterns \(SPHBody_Wall_#\.vtp, SPHBody_Water_#\.vtp\)"):
        find_snapshots(str(bodies))
    for error in (no_file,):
        assert "\n" not in str(error.value)


def test_the_case_takes_a_sequence_for_the_series_and_refuses_it_for_a_single_run(tmp_path):
    write_run(tmp_path / "run")
    case = series_case(tmp_path, "run/*.hdf5")
    s = series_snapshots(case)
    assert [os.path.basename(f) for f in s.files] == ["snap_3.hdf5", "snap_1.hdf5", "snap_2.hdf5", "snap_0.hdf5"]
    with pytest.raises(CaseError, match=r"particles\.path: run/\*\.hdf5 matches 4 files \(a sequence of snapshots\)"
                                        r": a run takes one file; python -m sph_slepc series .*series\.yaml runs them"):
        load_case(case)
    one = load_case(case, snapshot=s.files[0])
    assert one.particles.path == s.files[0] and one.text == open(case).read()
    with pytest.raises(CaseError, match=r"particles\.path: nowhere/\*\.vtk: the pattern matches no particle file"):
        series_snapshots(series_case(tmp_path, "nowhere/*.vtk", "nowhere.yaml"))
    lattice = tmp_path / "lattice.yaml"
    lattice.write_text(yaml.safe_dump({"particles": {"kind": "lattice", "dim": 2, "n": 8}}))
    with pytest.raises(CaseError, match=r"particles\.kind: a series needs kind: file"):
        series_snapshots(str(lattice))


def test_a_sequence_in_a_single_run_is_refused_in_one_line_exit_2(tmp_path, capsys, comm):
    pytest.importorskip("petsc4py")
    from sph_slepc import cli

    write_run(tmp_path / "run")
    case = series_case(tmp_path, "run")
    assert cli.main([case, "--output", str(tmp_path / "never.h5")]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1, err
        assert "particles.path: run matches 4 files (a sequence of snapshots)" in err and " series " in err
    assert not (tmp_path / "never.h5").exists()


# -- the driver ---------------------------------------------------------------------------------
def single_run_kappa(tmp_path, comm, file: str) -> dict:
    """The reference: a one-file case of the same keys, run by run_case as a single run is."""
    from sph_slepc.config import check_particles
    from sph_slepc.pipeline import run_case

    data = yaml.safe_load(open(series_case(tmp_path, "x", "tmp.yaml")))
    data["particles"]["path"] = file
    path = tmp_path / f"single-{os.path.basename(file)}.yaml"
    path.write_text(yaml.safe_dump(data))
    case = load_case(str(path))
    check_particles(case)
    r = run_case(case, comm, quiet=True)
    return {"condition_number": r.condition_number, "lambda_min": r.lambda_min, "lambda_max": r.lambda_max,
            "n_particles": r.n_particles}


def _quiet_series(case, out, comm) -> dict | None:
    """The series command on ``case`` (--quiet, to ``out``), collectively; its ``series/`` datasets
    read back on rank 0 (None elsewhere)."""
    assert run_series([str(case), "--output", str(out), "--quiet"]) == 0
    if comm.rank != 0:
        return None
    with h5py.File(out, "r") as f:
        return {key: f["series"][key][()] for key in f["series"]}


def run_series(argv, after_snapshot=None):
    from mpi4py import MPI

    from sph_slepc.studies import series

    return series.run_series(series.parse_args(argv), MPI.COMM_WORLD, after_snapshot)


def test_every_snapshot_is_the_single_run_of_its_file_in_time_order(tmp_path, comm, capsys):
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run")
    case = series_case(tmp_path, "run")
    out = tmp_path / "out" / "run.h5"
    assert run_series([case, "--output", str(out)]) == 0
    said = capsys.readouterr().out
    order = ["snap_3.hdf5", "snap_1.hdf5", "snap_2.hdf5", "snap_0.hdf5"]
    refs = [single_run_kappa(tmp_path, comm, str(tmp_path / "run" / name)) for name in order]  # collective
    if comm.rank != 0:
        return
    lines = [line for line in said.splitlines() if line.startswith("[")]
    assert [line.split()[1] for line in lines] == [f"run/{name}" for name in order]
    assert all(f"[{k + 1}/4]" in line and " left" in line for k, line in enumerate(lines))
    with h5py.File(out, "r") as f:
        s = {key: f["series"][key][()] for key in f["series"]}
        assert f.attrs["case"] == open(case).read() and f.attrs["ordering"] == "time"
        assert "petsc_version" in f.attrs and f.attrs["n_snapshots"] == 4 and "failed" not in f
    assert [x.decode() for x in s["source"]] == [f"run/{name}" for name in order]
    np.testing.assert_array_equal(s["time"], [0.05, 0.10, 0.20, 0.30])
    np.testing.assert_array_equal(s["index"], [0, 1, 2, 3])
    np.testing.assert_array_equal(s["n_particles"], [100, 81, 61, 64])
    for k, (name, ref) in enumerate(zip(order, refs)):  # both certified to tol = 1e-10 (warm or cold)
        for key in ("lambda_min", "lambda_max"):
            assert s[key][k] == pytest.approx(ref[key], rel=2e-10, abs=0), (name, key)
        assert s["condition_number"][k] == pytest.approx(ref["condition_number"], rel=4e-10, abs=0), name
    assert np.all(s["condition_number_error_estimate"] < 1e-9)
    assert np.all(s["lambda_min_error_estimate"] <= 1e-10) and np.all(s["lambda_max_error_estimate"] <= 1e-10)
    assert np.all(s["eigen_seconds"] > 0) and np.all(s["seconds"] >= s["eigen_seconds"])
    np.testing.assert_array_equal(s["warm_started"], [0, 1, 1, 1])  # each from the one before (N differs)
    np.testing.assert_array_equal(s["n_surface"], 0)
    for stem in ("run-kappa.png", "run-lambda.png", "run-n.png", "run.md"):
        assert (out.parent / stem).stat().st_size > 0
    report = (out.parent / "run.md").read_text()
    assert "| κ largest |" in report and "snap_3.hdf5" in report and "t = 0.05" in report


def test_a_cold_series_is_the_single_runs_to_rounding(tmp_path, comm):
    """--cold: every solve from scratch, so each snapshot is its single run's bits but rounding."""
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run")
    out = tmp_path / "out" / "cold.h5"
    assert run_series([series_case(tmp_path, "run"), "--output", str(out), "--cold"]) == 0
    order = ["snap_3.hdf5", "snap_1.hdf5", "snap_2.hdf5", "snap_0.hdf5"]
    refs = [single_run_kappa(tmp_path, comm, str(tmp_path / "run" / name)) for name in order]  # collective
    if comm.rank != 0:
        return
    with h5py.File(out, "r") as f:
        s = {key: f["series"][key][()] for key in f["series"]}
    np.testing.assert_array_equal(s["warm_started"], 0)
    for k, (name, ref) in enumerate(zip(order, refs)):
        for key in ("condition_number", "lambda_min", "lambda_max"):
            assert s[key][k] == pytest.approx(ref[key], rel=1e-12, abs=0), (name, key)


def test_ppe_iterations_of_each_preconditioner_are_stored(tmp_path, comm):
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run", SNAPSHOTS[:2])
    case = tmp_path / "ppe.yaml"
    data = yaml.safe_load(open(series_case(tmp_path, "run")))
    data["solve"]["preconditioners"] = ["jacobi", "sor"]
    case.write_text(yaml.safe_dump(data))
    out = tmp_path / "ppe.h5"
    assert run_series([str(case), "--output", str(out), "--quiet"]) == 0
    if comm.rank == 0:
        with h5py.File(out, "r") as f:
            for name in ("jacobi", "sor"):
                its = f["series/ppe_iterations"][name][()]
                assert len(its) == 2 and np.all(its > 0)
        assert (tmp_path / "ppe-ppe.png").stat().st_size > 0


def test_resume_after_an_interruption_gives_the_uninterrupted_series(tmp_path, comm, capsys):
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run")
    case = series_case(tmp_path, "run")
    whole, cut = tmp_path / "whole.h5", tmp_path / "cut.h5"
    # --cold: a resumed series starts its next snapshot cold, so only cold runs are the same bits
    assert run_series([case, "--output", str(whole), "--quiet", "--cold"]) == 0

    def interrupt(index):
        raise KeyboardInterrupt  # as Ctrl-C or SIGTERM would, once the first snapshot is written

    assert run_series([case, "--output", str(cut), "--cold"], after_snapshot=interrupt) == 130
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "interrupted; 1 finished snapshots kept in" in err
        with h5py.File(cut, "r") as f:
            assert [x.decode() for x in f["series/source"][()]] == ["run/snap_3.hdf5"]
    assert run_series([case, "--output", str(cut), "--resume", "--cold"]) == 0
    said = capsys.readouterr().out
    if comm.rank != 0:
        return
    assert "1 done already, 3 to run (--resume)" in said
    assert [line.split()[1] for line in said.splitlines() if line.startswith("[")] == \
        ["run/snap_1.hdf5", "run/snap_2.hdf5", "run/snap_0.hdf5"]
    with h5py.File(whole, "r") as a, h5py.File(cut, "r") as b:
        for key in ("source", "time", "index", "n_particles", "condition_number", "lambda_min", "lambda_max",
                    "condition_number_error_estimate"):
            np.testing.assert_array_equal(a["series"][key][()], b["series"][key][()], err_msg=key)


def test_resume_refuses_a_file_of_another_case_text(tmp_path, comm, capsys):
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run", SNAPSHOTS[:1])
    case = series_case(tmp_path, "run")
    out = tmp_path / "s.h5"
    assert run_series([case, "--output", str(out), "--quiet"]) == 0
    other = series_case(tmp_path, "run", "other.yaml", array="fluid")
    capsys.readouterr()
    assert run_series([other, "--output", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1
        assert "--resume: " in err and "was written for another case text (run)" in err


def bad_run(folder, kind: str) -> None:
    """Three snapshots, snap_1 bad: no mass field (volumes m/rho) or no fluid array (first in time),
    or a 3-D set (second in time, after a 2-D one)."""
    write_run(folder, SNAPSHOTS[:3])
    x = jittered(8, 1)
    bad = {"no-mass": fluid(x, with_mass=False),
           "3-d": fluid(jittered(4, 1, dim=3)),
           "no-array": {"water": fluid(x)["fluid"]}}[kind]
    write_pysph_hdf5(folder / "snap_1.hdf5", bad, t=0.25 if kind == "3-d" else 0.10)


@pytest.mark.parametrize("kind, message", [
    ("no-mass", r"particles\.volumes: .*snap_1\.hdf5: no field m or mass for the volumes"),
    ("3-d", r"particles\.dim: run/snap_1\.hdf5: a 3-D snapshot \(x, y, z vary\) in a series of 2-D ones"),
    ("no-array", r"particles\.array: .*snap_1\.hdf5: no particle array 'fluid' \(the file has water\)"),
])
def test_a_bad_snapshot_stops_the_series_or_is_skipped(tmp_path, comm, capsys, kind, message):
    pytest.importorskip("petsc4py")
    import re

    bad_run(tmp_path / "run", kind)
    extra = {"array": "fluid"} if kind == "no-array" else {}
    case = series_case(tmp_path, "run", **extra)
    stopped, skipped = tmp_path / "stop.h5", tmp_path / "skip.h5"
    assert run_series([case, "--output", str(stopped), "--quiet"]) == 2
    err = capsys.readouterr().err
    done_before = ["run/snap_2.hdf5"] if kind == "3-d" else []
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1, err
        assert re.search(message, err), err
        assert f"{len(done_before)} finished snapshots kept in" in err
        if done_before:
            with h5py.File(stopped, "r") as f:
                assert [x.decode() for x in f["series/source"][()]] == done_before
    assert run_series([case, "--output", str(skipped), "--quiet", "--on-error", "skip"]) == 0
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "skipped [" in err and re.search(message, err)
        with h5py.File(skipped, "r") as f:
            assert sorted(x.decode() for x in f["series/source"][()]) == ["run/snap_0.hdf5", "run/snap_2.hdf5"]
            assert [x.decode() for x in f["failed/source"][()]] == ["run/snap_1.hdf5"]
            assert f["failed/kind"][0].decode() == "bad input" and re.search(message, f["failed/reason"][0].decode())


def test_non_convergence_exits_1_with_stop_and_is_recorded_with_skip(tmp_path, comm, capsys):
    pytest.importorskip("petsc4py")
    write_run(tmp_path / "run", SNAPSHOTS[:2])
    case = series_case(tmp_path, "run")
    hard = ["-lambda_min_eps_max_it", "1", "-lambda_min_eps_tol", "1e-14"]
    assert run_series([case, "--output", str(tmp_path / "a.h5"), "--quiet", *hard]) == 1
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "run/snap_1.hdf5: lambda_min: SLEPc did not converge" in err and len(err.strip().splitlines()) == 1
    assert run_series([case, "--output", str(tmp_path / "b.h5"), "--quiet", "--on-error", "skip", *hard]) == 0
    if comm.rank == 0:
        with h5py.File(tmp_path / "b.h5", "r") as f:
            assert len(f["series/source"]) == 0 and len(f["failed/source"]) == 2
            assert {x.decode() for x in f["failed/kind"][()]} == {"not converged"}


def test_a_snapshot_that_cannot_fit_is_bad_input_with_the_carried_vectors_counted(tmp_path, comm, capsys,
                                                                                    monkeypatch):
    """The single run's memory refusal per snapshot, with the previous snapshot's carried vectors
    beside the plan: a limit that both snapshots' plans fit but not the second's with the first's
    vectors refuses the second (bad input: recorded with --on-error skip), and a --cold series,
    which carries nothing, runs both."""
    pytest.importorskip("petsc4py")
    from sph_slepc.config import check_particles
    from sph_slepc.pipeline import run_case
    from sph_slepc.solve.petsc.limits import plan_of, ranks_on_node

    write_run(tmp_path / "run", [SNAPSHOTS[0], SNAPSHOTS[2]])  # in time: snap_2 (61 particles), then snap_0 (64)
    case = series_case(tmp_path, "run")
    first, second = (load_case(case, snapshot=str(tmp_path / "run" / f)) for f in ("snap_2.hdf5", "snap_0.hdf5"))
    check_particles(first)
    carried = run_case(first, comm, quiet=True, carry=True).carried
    assert carried.nbytes >= carried.positions.nbytes + sum(f.nbytes for f in carried.fields.values()) > 0
    plans = [plan_of(c, comm.size)[0].memory_per_rank for c in (first, second)]
    assert plans[0] <= plans[1]
    here = ranks_on_node(comm)[0]
    monkeypatch.setenv("SPH_SLEPC_MEMORY_LIMIT", repr(here * (plans[1] + 0.5 * carried.nbytes)))
    out = tmp_path / "skip.h5"
    assert run_series([case, "--output", str(out), "--quiet", "--on-error", "skip"]) == 0
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "skipped [2/2] run/snap_0.hdf5: bad input: run/snap_0.hdf5: particles: the run needs about" in err
        assert "the previous snapshot's vectors" in err
        with h5py.File(out, "r") as f:
            assert [x.decode() for x in f["series/source"][()]] == ["run/snap_2.hdf5"]
            assert [x.decode() for x in f["failed/source"][()]] == ["run/snap_0.hdf5"]
    assert run_series([case, "--output", str(tmp_path / "cold.h5"), "--quiet", "--cold"]) == 0
    if comm.rank == 0:
        with h5py.File(tmp_path / "cold.h5", "r") as f:
            assert len(f["series/source"]) == 2


def test_the_command_line_of_a_series(tmp_path, capsys, comm):
    pytest.importorskip("petsc4py")
    from sph_slepc import cli

    assert "series" in cli.COMMANDS
    assert cli.main(["series", "--help"]) == 0
    assert "--on-error stop|skip" in capsys.readouterr().out
    write_run(tmp_path / "run", SNAPSHOTS[:1])
    case = series_case(tmp_path, "run")
    assert cli.main(["series", case, "--on-error", "later"]) == 2
    assert cli.main(["series", case, "--resum"]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "--on-error: stop or skip, not 'later'" in err and "unknown option --resum" in err
    empty = series_case(tmp_path, "nothing/*.hdf5", "empty.yaml")
    assert cli.main(["series", empty]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert "particles.path: nothing/*.hdf5: the pattern matches no particle file" in err


@pytest.mark.skipif(int(os.environ.get("OMPI_COMM_WORLD_SIZE", os.environ.get("PMI_SIZE", "1"))) > 1,
                    reason="the subprocess runs in the serial pass only")
def test_sigterm_keeps_the_finished_snapshots_and_resume_completes_them(tmp_path):
    """A real interruption: the series as a process, SIGTERM once its file holds a snapshot; exit 130,
    the file holds what finished; --resume runs the rest."""
    import signal
    import subprocess
    import sys
    import time

    folder = tmp_path / "run"
    folder.mkdir()
    for k in range(16):
        write_pysph_hdf5(folder / f"big_{k}.hdf5", fluid(jittered(30, k), k), t=0.1 * k)
    case = series_case(tmp_path, "run/*.hdf5")
    out = tmp_path / "s.h5"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [os.path.join(os.path.dirname(
        os.path.dirname(os.path.abspath(__file__))), "src"), os.environ.get("PYTHONPATH")])))
    command = [sys.executable, "-m", "sph_slepc", "series", case, "--output", str(out)]
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while not out.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "interrupted;" in err and "finished snapshots kept in" in err
    with h5py.File(out, "r") as f:
        first = [x.decode() for x in f["series/source"][()]]
    assert 1 <= len(first) < 16 and first == [f"run/big_{k}.hdf5" for k in range(len(first))]
    done = subprocess.run(command + ["--resume", "--quiet"], cwd=tmp_path, capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    with h5py.File(out, "r") as f:
        assert [x.decode() for x in f["series/source"][()]] == [f"run/big_{k}.hdf5" for k in range(16)]
        np.testing.assert_array_equal(f["series/time"][()], 0.1 * np.arange(16))


def test_a_jump_of_kappa_is_explained_by_the_nearly_detached_group_in_the_series_file(tmp_path, comm):
    """The DualSPHysics-shaped sample of PySPH's dam break (three snapshots, N = 2 278, κ by LAPACK):
    at t = 0 no particle is detached; at t = 0.8 s κ ≈ 5.7e12 from a droplet of three particles
    held by one pair of 7e-13 of the largest row sum, at the last a single splash particle. The
    series file holds κ's lower bound from one indicator beside κ: a bound (within κ's own
    rounding, ε‖A‖/λ_min ≈ 1e-3 here) and, where the run warned, most of κ."""
    pytest.importorskip("petsc4py")
    folder = os.path.join(os.path.dirname(__file__), "..", "cases", "data", "series", "dualsphysics-dam-break-2d")
    case = tmp_path / "dsph.yaml"
    case.write_text(yaml.safe_dump({
        "particles": {"kind": "file", "path": os.path.abspath(folder) + "/Part_*.vtk", "dim": 2, "spacing": 0.03,
                      "volumes": "m/rho"},
        "kernel": {"name": "quintic-spline", "h_over_dr": 1.3},
        "solve": {"extremes": False, "spectrum": "full"},
        "output": {"file": str(tmp_path / "dsph.h5"), "plots": False}}))
    out = tmp_path / "out.h5"
    s = _quiet_series(case, out, comm)
    if s is None:
        return
    kappa, bound = s["condition_number"], s["kappa_lower_bound"]
    np.testing.assert_array_equal(s["n_detached"], [0, 3, 1])
    assert np.all(bound <= kappa * (1 + 1e-2))
    assert kappa[0] < 1e4 and np.all(kappa[1:] > 1e6)
    assert np.all(bound[1:] >= 0.5 * kappa[1:])
    report = (out.parent / "out.md").read_text()
    assert f"| 3 (κ ≥ {bound[1]:.3g}) |" in report and f"| 1 (κ ≥ {bound[2]:.3g}) |" in report


@pytest.mark.parametrize("run, reduced", [("taylor-green-sisph-perturbed-2d-n101-steps", [0, 1, 1, 1]),
                                          ("taylor-green-sisph-2d-n101-steps", [0, 0, 0, 0])])
def test_a_real_series_solves_a_separated_top_for_two_values_and_a_plateau_for_three(tmp_path, comm, run, reduced):
    """PySPH's SISPH Taylor–Green at every step (the committed runs): from a perturbed lattice the
    top two values are 1.9e-4 of λ_max apart (ARPACK), far past 100 tol, and λ_max moves 1e-5 a
    step, so every warm snapshot's λ_max is solved for those two (``series/lambda_max_reduced``);
    from the perfect lattice the top is a plateau (4 + 4 values within 8.5e-9), never reduced."""
    pytest.importorskip("petsc4py")
    root = os.path.join(os.path.dirname(__file__), "..", "cases")
    with open(os.path.join(root, "series", f"{run}.yaml")) as fh:
        data = yaml.safe_load(fh)
    data["particles"]["path"] = os.path.abspath(os.path.join(root, "data", "series", run, "*.hdf5"))
    data["solve"]["tol"] = 1e-8
    data["output"] = {"plots": False, "report": True}
    case = tmp_path / "case.yaml"  # each rank's own folder, as the other tests here
    case.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "out.h5"
    s = _quiet_series(case, out, comm)
    if s is None:
        return
    np.testing.assert_array_equal(s["warm_started"], [0, 1, 2, 2])
    np.testing.assert_array_equal(s["lambda_max_reduced"], reduced)
    assert np.all(s["lambda_max_error_estimate"] <= 1e-8) and np.all(s["lambda_min_error_estimate"] <= 1e-8)
    assert ("λ_max: top two" in (tmp_path / "out.md").read_text()) == any(reduced)
