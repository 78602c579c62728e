"""The coordinates a particle file's set takes (``particles.axes``): a 2-D DualSPHysics run in the
x–z plane (y constant) read as 2-D by ``auto``, the same κ as the set written in x–y through the
real pipeline (1 and 2 ranks: the suite's two passes); axes given; a flat set with ``dim`` too
large refused; a PySPH file's ``h`` array against the case's h; wall particles of a second file
taking the fluid's axes."""
import numpy as np
import pytest
import yaml
from particle_files import pysph_properties, write_csv, write_pysph_hdf5, write_pysph_npz, write_vtk_polydata

from sph_slepc.config import CaseError, check_particles, load_case
from sph_slepc.particles import FileParticles, Lattice, ParticleFileError

DUALSPHYSICS = ("Pos.x [m]", "Pos.y [m]", "Pos.z [m]")  # the header of DualSPHysics' PartCsv


def planar_set(n=7, seed=3):
    """A jittered n × n free-surface set in the plane (δr = 1)."""
    return Lattice(2, n, periodic=False, jitter=0.25, seed=seed).positions(np.arange(n * n))


def in_xz(x, y=0.0):
    """The 2-D set ``x`` in the x–z plane at y: (x, y, z) = (x₀, y, x₁)."""
    return np.c_[x[:, 0], np.full(len(x), y), x[:, 1]]


def write_dualsphysics_csv(path, x3, kind):
    write_csv(path, x3, {"Idp": np.arange(len(x3)), "Type": kind}, names=DUALSPHYSICS, sep=";")


def in_file_order(p):
    """The set's positions in its file's order."""
    x = p.positions(np.arange(p.n_particles))
    out = np.empty_like(x)
    out[p.source_index] = x
    return out


def file_case(path, **particles):
    return {"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0, **particles},
            "kernel": {"name": "wendland-c2", "h_over_dr": 2.0}, "solve": {"tol": 1e-11},
            "output": {"plots": False, "report": False}}


# -- auto: the plane of a 2-D run ---------------------------------------------------------------
def test_auto_reads_an_xz_csv_and_vtk_as_2d(tmp_path):
    x = planar_set()
    write_dualsphysics_csv(tmp_path / "xz.csv", in_xz(x), np.zeros(len(x)))
    write_vtk_polydata(tmp_path / "xz.vtk", in_xz(x, 0.5), {"Type": np.zeros(len(x))})
    for name, y in (("xz.csv", 0), ("xz.vtk", 0.5)):
        p = FileParticles(str(tmp_path / name), 2, 1.0)
        np.testing.assert_array_equal(in_file_order(p), x)
        assert p.chosen_axes.names == ("x", "z") and p.warning == ""
        assert f"axes x, z (y is constant, {y:g}): a 2-D run in the x–z plane, as DualSPHysics writes them" in p.summary
    write_csv(tmp_path / "xy.csv", x, {})
    plain = FileParticles(str(tmp_path / "xy.csv"), 2, 1.0)
    assert plain.chosen_axes.names == ("x", "y") and "axes" not in plain.summary  # as before
    write_csv(tmp_path / "xz-no-y.csv", x, {}, names=("x", "z"))  # a CSV without y: y = 0
    np.testing.assert_array_equal(in_file_order(FileParticles(str(tmp_path / "xz-no-y.csv"), 2, 1.0)), x)


def test_an_xz_file_has_the_kappa_of_the_same_set_in_xy(tmp_path, write_case, comm):
    """κ through the real pipeline: the DualSPHysics-shaped CSV and the PartVTK-shaped file in the
    x–z plane, free surface and periodic (the box along x, z), as the set written in x–y."""
    pytest.importorskip("petsc4py")
    from sph_slepc.pipeline import run_case

    x = planar_set()
    write_csv(tmp_path / "xy.csv", x, {})
    write_dualsphysics_csv(tmp_path / "xz.csv", in_xz(x), np.full(len(x), 3.0))
    write_vtk_polydata(tmp_path / "xz.vtk", in_xz(x, -1.25), {"Type": np.zeros(len(x))})
    for box in (None, [7.0, 7.0]):
        kappa = {}
        for name in ("xy.csv", "xz.csv", "xz.vtk"):
            case = load_case(write_case(file_case(tmp_path / name, **({"box": box} if box else {}))))
            check_particles(case)
            kappa[name] = run_case(case, comm, quiet=True).condition_number
        assert kappa["xz.csv"] == pytest.approx(kappa["xy.csv"], rel=1e-9), box
        assert kappa["xz.vtk"] == pytest.approx(kappa["xy.csv"], rel=1e-9), box


def test_auto_drops_a_third_coordinate_that_varies_with_a_warning(tmp_path):
    """More coordinates vary than dim: the first dim are kept (as before), the log says which
    were dropped and that they vary."""
    rng = np.random.default_rng(1)
    x3 = np.c_[planar_set(), rng.random(49)]
    write_csv(tmp_path / "xyz.csv", x3, {})
    p = FileParticles(str(tmp_path / "xyz.csv"), 2, 1.0)
    np.testing.assert_array_equal(in_file_order(p), x3[:, :2])
    assert "axes x, y (z varies and is dropped)" in p.summary
    assert "z in [" in p.warning and "varies and is dropped" in p.warning and "particles.dim: 3" in p.warning


# -- axes given -------------------------------------------------------------------------------
def test_axes_given_are_taken_as_given(tmp_path, write_case):
    rng = np.random.default_rng(2)
    x3 = np.c_[planar_set()[:, 0], rng.random(49), planar_set()[:, 1]]  # y varies too
    write_csv(tmp_path / "xyz.csv", x3, {})
    case = load_case(write_case(file_case(tmp_path / "xyz.csv", axes=["x", "z"])))
    check_particles(case)
    np.testing.assert_array_equal(in_file_order(case.particles), x3[:, [0, 2]])
    assert "axes x, z (particles.axes)" in case.particles.summary and case.particles.warning == ""
    case = load_case(write_case(file_case(tmp_path / "xyz.csv", axes=["z", "y"])))
    np.testing.assert_array_equal(in_file_order(case.particles), x3[:, [2, 1]])
    with pytest.raises(CaseError, match=r"particles\.axes: needs 2 names of x, y, z, one per dimension"):
        load_case(write_case(file_case(tmp_path / "xyz.csv", axes=["x", "y", "z"])))
    with pytest.raises(CaseError, match=r"particles\.axes: must be auto or a list of distinct names from x, y, z"):
        load_case(write_case(file_case(tmp_path / "xyz.csv", axes=["x", "x"])))
    write_csv(tmp_path / "xz.csv", in_xz(planar_set()), {})
    case = load_case(write_case(file_case(tmp_path / "xz.csv", axes=["x", "y"])))
    with pytest.raises(CaseError, match=r"particles\.axes: .*every particle has y = 0, a coordinate of axes \[x, y\]: "
                                        r"a 2-D set; use axes \[x, z\] \(or auto\)"):
        check_particles(case)


# -- a flat set with dim too large ------------------------------------------------------------
def test_dim_3_on_a_flat_set_is_one_line_exit_2_and_no_results(tmp_path, capsys, comm):
    pytest.importorskip("petsc4py")
    from sph_slepc import cli

    write_dualsphysics_csv(tmp_path / "xz.csv", in_xz(planar_set()), np.zeros(49))
    case = tmp_path / "flat.yaml"
    case.write_text(yaml.safe_dump(file_case("xz.csv", dim=3)))
    out = tmp_path / "never.h5"
    assert cli.main([str(case), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1, err
        assert f"{case}: particles.dim: " in err and "xz.csv: every particle has y = 0: a 2-D set, and dim is 3; " \
            "use dim: 2 (axes auto picks x, z)" in err, err
    assert not out.exists()


def test_a_line_in_3d_and_round_off_in_the_flat_coordinate(tmp_path):
    """A set on the z axis with dim: 2 names the two constant coordinates; a flat coordinate
    with round-off (1e-14 on a set of extent 6) is constant."""
    z = np.arange(8.0)
    write_csv(tmp_path / "line.csv", np.c_[np.full(8, 2.0), np.full(8, 3.0), z], {})
    with pytest.raises(ParticleFileError, match=r"every particle has x = 2 and y = 3: a 1-D set, and dim is 2; "
                                                r"use dim: 1 \(axes auto picks z\)") as err:
        FileParticles(str(tmp_path / "line.csv"), 2, 1.0).check()
    assert err.value.key == "dim"
    x3 = in_xz(planar_set())
    x3[:, 1] += 1e-14 * np.random.default_rng(0).standard_normal(49)
    write_csv(tmp_path / "noisy.csv", x3, {})
    assert FileParticles(str(tmp_path / "noisy.csv"), 2, 1.0).chosen_axes.names == ("x", "z")


# -- PySPH's h ----------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", ["hdf5", "npz"])
def test_a_pysph_h_that_is_not_the_cases_is_refused(tmp_path, write_case, suffix):
    x = planar_set()
    write = write_pysph_hdf5 if suffix == "hdf5" else write_pysph_npz
    for name, h in (("h2", np.full(49, 2.0 * (1 + 1e-8))), ("h15", np.full(49, 1.5)),
                    ("hvar", np.linspace(1.9, 2.1, 49))):
        write(tmp_path / f"{name}.{suffix}", {"fluid": pysph_properties(x, {"h": h})})
    check_particles(load_case(write_case(file_case(tmp_path / f"h2.{suffix}"))))  # h = 2 × 1, within 1e-6
    with pytest.raises(CaseError, match=rf"kernel\.h_over_dr: 2 gives h = 2 with particles\.spacing 1, and "
                                        rf"\S*h15\.{suffix} has h = 1\.5 \(h/δr = 1\.5 for this spacing\)"):
        check_particles(load_case(write_case(file_case(tmp_path / f"h15.{suffix}"))))
    check_particles(load_case(write_case(file_case(tmp_path / f"h15.{suffix}", spacing=0.75))))
    with pytest.raises(CaseError, match=r"kernel\.h_over_dr: \S*hvar\.\w+ has a variable h \(from 1\.9 to 2\.1\), "
                                        r"and the operator takes one h"):
        check_particles(load_case(write_case(file_case(tmp_path / f"hvar.{suffix}"))))
    write_csv(tmp_path / "h15.csv", x, {"h": np.full(49, 1.5)})  # a field h of another format: not PySPH's
    check_particles(load_case(write_case(file_case(tmp_path / "h15.csv"))))


def test_file_h_ignore_runs_another_operator_on_the_same_positions(tmp_path, write_case, comm):
    """file_h: ignore takes the case's h over the file's (the log says so), and then the set is the
    same as a CSV of the positions with no h at all: the same κ."""
    from sph_slepc.pipeline import run_case

    x = planar_set()
    write_pysph_hdf5(tmp_path / "h15.hdf5", {"fluid": pysph_properties(x, {"h": np.full(49, 1.5)})})
    write_csv(tmp_path / "same.csv", x, {})
    with pytest.raises(CaseError, match=r"kernel\.h_over_dr: 2 gives h = 2"):
        check_particles(load_case(write_case(file_case(tmp_path / "h15.hdf5", file_h="check"))))
    case = load_case(write_case(file_case(tmp_path / "h15.hdf5", file_h="ignore")))
    check_particles(case)
    assert "the file's own h (1.5) ignored (file_h: ignore)" in case.particles.summary
    same = load_case(write_case(file_case(tmp_path / "same.csv")))
    check_particles(same)
    kappa = [run_case(c, comm, quiet=True).condition_number for c in (case, same)]
    assert kappa[0] == pytest.approx(kappa[1], rel=1e-12)


# -- wall particles of a second file take the fluid's axes -------------------------------------
def wall_sites(n, layers=2):
    """Cell centres of the layers of width ``layers`` around the box [0, n]²."""
    c = np.arange(-layers, n + layers) + 0.5
    sites = np.array([(a, b) for a in c for b in c])
    return sites[~np.all((sites > 0) & (sites < n), axis=1)]


def test_walls_from_a_second_file_in_the_xz_plane(tmp_path, write_case, comm):
    pytest.importorskip("petsc4py")
    from sph_slepc.pipeline import run_case

    n = 6
    x = Lattice(2, n, periodic=False, jitter=0.2, seed=7).positions(np.arange(n * n))
    walls = wall_sites(n)
    write_csv(tmp_path / "fluid-xy.csv", x, {})
    write_csv(tmp_path / "walls-xy.csv", walls, {})
    write_dualsphysics_csv(tmp_path / "fluid-xz.csv", in_xz(x), np.full(len(x), 3.0))
    write_vtk_polydata(tmp_path / "walls-xz.vtk", in_xz(walls), {"Type": np.zeros(len(walls))})
    kappa = {}
    for plane in ("xy", "xz"):
        wall_file = f"walls-{plane}.csv" if plane == "xy" else "walls-xz.vtk"
        case = load_case(write_case(file_case(tmp_path / f"fluid-{plane}.csv",
                                              walls={"model": "extrapolated", "path": str(tmp_path / wall_file)})))
        check_particles(case)
        np.testing.assert_array_equal(case.particles.wall_particles(), walls)
        kappa[plane] = run_case(case, comm, quiet=True).condition_number
    assert kappa["xz"] == pytest.approx(kappa["xy"], rel=1e-9)
    off = in_xz(walls)
    off[5, 1] = 1.0  # one wall particle off the fluid's plane y = 0
    write_csv(tmp_path / "walls-off.csv", off, {})
    case = load_case(write_case(file_case(tmp_path / "fluid-xz.csv",
                                          walls={"model": "extrapolated", "path": str(tmp_path / "walls-off.csv")})))
    with pytest.raises(CaseError, match=r"particles\.walls\.path: \S*walls-off\.csv: wall particle 5 \(file "
                                        r"walls-off\.csv\) is at y = 1, off the fluid's y = 0"):
        check_particles(case)
