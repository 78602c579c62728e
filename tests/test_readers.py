"""Particle files: PySPH HDF5/npz, meshio formats and CSV give the same set (positions, volumes,
κ through the pipeline), and every bad file is a one-line error naming the key."""
import numpy as np
import pytest
from particle_files import (
    dense_symmetrised,
    pysph_properties,
    write_all,
    write_csv,
    write_meshio,
    write_pysph_hdf5,
    write_pysph_npz,
    write_vtk_polydata,
)

from sph_slepc.config import CaseError, check_particles, load_case
from sph_slepc.kernels import make_kernel
from sph_slepc.particles import (
    FileParticles,
    Lattice,
    NonUniformVolumeError,
    ParticleFileError,
    detect_format,
)
from sph_slepc.particles.readers import read_raw

N_SIDE = 10


def sample_set(seed=5):
    """A jittered periodic 10 × 10 set (box 10 × 10) with masses and densities."""
    x = Lattice(2, N_SIDE, jitter=0.3, seed=seed).positions(np.arange(N_SIDE**2))
    rng = np.random.default_rng(seed)
    rho = 1000.0 * (1.0 + 0.05 * rng.standard_normal(len(x)))
    m = 1000.0 * (1.0 + 0.02 * rng.standard_normal(len(x)))
    vol = m / rho
    return x, {"m": m, "rho": rho, "vol": vol, "p": rng.random(len(x))}


BOX = (float(N_SIDE), float(N_SIDE))


@pytest.fixture
def files(tmp_path):
    x, fields = sample_set()
    return x, fields, write_all(tmp_path, x, fields)


def test_format_is_found_from_the_file(files):
    _, _, paths = files
    assert detect_format(paths["pysph-hdf5"]) == "pysph-hdf5"
    assert detect_format(paths["pysph-npz"]) == "pysph-npz"
    assert detect_format(paths["csv"]) == "csv"
    for k in ("vtu", "vtk", "xdmf"):
        assert detect_format(paths[k]) == "meshio"
    for k in ("vtk-polydata-binary", "vtk-polydata-ascii"):
        assert detect_format(paths[k]) == "vtk-polydata"
    assert detect_format(paths["vtp-ascii"]) == detect_format(paths["vtp-binary"]) == "vtp"


@pytest.mark.parametrize("volumes", ["uniform", "m/rho", "vol", "m / rho"])
def test_every_format_gives_the_same_positions_and_volumes(files, volumes):
    x, fields, paths = files
    expected_v = fields["m"] / fields["rho"] if volumes != "uniform" else np.full(len(x), 1.0)
    for fmt, path in paths.items():
        p = FileParticles(path, 2, 1.0, BOX, volume_source=volumes)
        got = p.positions(np.arange(p.n_particles))
        np.testing.assert_array_equal(got, x[p.source_index], err_msg=fmt)
        v = p.volumes(np.arange(p.n_particles))
        np.testing.assert_allclose(v, expected_v[p.source_index], rtol=1e-15, err_msg=fmt)
        assert p.n_wrapped == 0 and p.periodic
        if volumes == "uniform":
            assert p.uniform_volume == 1.0 and p.volume == 1.0
        else:
            assert p.uniform_volume is None
            with pytest.raises(NonUniformVolumeError, match="volumes differ"):
                p.volume
        assert str(len(x)) in p.summary
        if fmt.startswith("pysph"):
            assert p.time == 0.5 and "array fluid" in p.summary


def test_uniform_volume_of_a_constant_field(tmp_path):
    x, fields = sample_set()
    path = str(tmp_path / "c.vtu")
    write_meshio(path, x, {"V": np.full(len(x), 0.81)})
    p = FileParticles(path, 2, 0.9, volume_source="V")
    assert p.uniform_volume == 0.81 and p.volume == 0.81
    np.testing.assert_array_equal(p.volumes([3, 1]), [0.81, 0.81])


def test_dualsphysics_like_csv_with_semicolons_and_units(tmp_path):
    x, fields = sample_set()
    path = tmp_path / "part.csv"
    write_csv(path, x, {"Mass [kg]": fields["m"], "Rhop [kg/m^3]": fields["rho"]},
              names=("Pos.x [m]", "Pos.y [m]"), sep=";")
    p = FileParticles(str(path), 2, 1.0, BOX, volume_source="m/rho")
    np.testing.assert_allclose(p.volumes(np.arange(100)), (fields["m"] / fields["rho"])[p.source_index], rtol=1e-15)


def test_dualsphysics_partcsv_head_lines_and_trailing_separators(tmp_path):
    """PartCSV as DualSPHysics' JOutputCsv writes it: head lines (here the time and the count)
    above the header, every name and value followed by ';', a 2-D run in the x–z plane."""
    x, fields = sample_set()
    lines = ["Time [s];Count;", f"0.500000;{len(x)};",
             "Pos.x [m];Pos.y [m];Pos.z [m];Idp;Vel.x [m/s];Vel.y [m/s];Vel.z [m/s];Rhop [kg/m^3];Mass [kg];Type;"]
    for i, (a, b) in enumerate(x):
        lines.append(f"{a:.12E};{0.0:.12E};{b:.12E};{i};0;0;0;{fields['rho'][i]:.9E};{fields['m'][i]:.9E};3;")
    path = tmp_path / "PartFluid_0001.csv"
    path.write_text("\n".join(lines) + "\n")
    raw = read_raw(str(path))
    assert raw.points.shape == (len(x), 3) and "" not in raw.fields
    assert {"Idp", "Rhop [kg/m^3]", "Mass [kg]", "Type"} <= set(raw.fields)
    p = FileParticles(str(path), 2, 1.0, volume_source="m/rho")
    assert p.chosen_axes.names == ("x", "z")
    got = p.positions(np.arange(len(x)))
    np.testing.assert_allclose(got, x[p.source_index], rtol=1e-11)
    np.testing.assert_allclose(p.volumes(np.arange(len(x))), (fields["m"] / fields["rho"])[p.source_index], rtol=1e-8)
    (tmp_path / "nohead.csv").write_text("Time [s];Count;\n0.5;3;\n")
    _fails(tmp_path / "nohead.csv", "no column for coordinate x")


def test_pysph_array_choice(tmp_path):
    x, fields = sample_set()
    props = pysph_properties(x, fields)
    wall = pysph_properties(x[:10] + 50.0, {})
    for writer, ext in ((write_pysph_hdf5, "hdf5"), (write_pysph_npz, "npz")):
        two = str(tmp_path / f"two.{ext}")
        writer(two, {"fluid": props, "solid": wall})
        assert FileParticles(two, 2, 1.0).n_particles == 100  # fluid by default
        assert FileParticles(two, 2, 1.0, array="solid").n_particles == 10
        other = str(tmp_path / f"other.{ext}")
        writer(other, {"water": props, "solid": wall})
        with pytest.raises(ParticleFileError, match="none is 'fluid'") as err:
            FileParticles(other, 2, 1.0).check()
        assert err.value.key == "array"
        with pytest.raises(ParticleFileError, match="no particle array 'air'"):
            FileParticles(two, 2, 1.0, array="air").check()
        one = str(tmp_path / f"one.{ext}")
        writer(one, {"water": props})
        assert FileParticles(one, 2, 1.0).n_particles == 100  # the only one


def test_pysph_ghost_and_remote_particles_are_left_out(tmp_path):
    x, fields = sample_set()
    ghosts = x[:7] + [N_SIDE, 0.0]  # periodic copies, as PySPH keeps them with only_real=False
    everything = np.r_[ghosts[:3], x, ghosts[3:]]
    props = pysph_properties(everything, {"tag": np.r_[np.full(3, 2.0), np.zeros(100), np.full(4, 1.0)]})
    for writer, ext in ((write_pysph_hdf5, "hdf5"), (write_pysph_npz, "npz")):
        path = str(tmp_path / f"g.{ext}")
        writer(path, {"fluid": props})
        p = FileParticles(path, 2, 1.0, BOX)
        assert p.n_particles == 100 and "7 remote/ghost particles" in p.summary
        np.testing.assert_array_equal(p.positions(np.arange(100)), everything[p.source_index])
        assert sorted(p.source_index) == list(range(3, 103))


def test_wrap_or_refuse_particles_outside_the_box(tmp_path):
    x, fields = sample_set()
    y = x.copy()
    y[:3, 0] -= N_SIDE  # three particles one box to the left
    y[5, 1] += N_SIDE
    path = str(tmp_path / "out.csv")
    write_csv(path, y, {})
    p = FileParticles(path, 2, 1.0, BOX)
    assert p.n_wrapped == 4 and "4 wrapped" in p.summary
    np.testing.assert_allclose(p.positions(np.arange(100)), x[p.source_index], atol=1e-12)
    with pytest.raises(ParticleFileError, match="4 particles outside the periodic box") as err:
        FileParticles(path, 2, 1.0, BOX, outside="error").check()
    assert err.value.key == "box"


def _fails(path, match, key="path", **kw):
    with pytest.raises(ParticleFileError, match=match) as err:
        FileParticles(str(path), 2, 1.0, kw.pop("box", None), **kw).check()
    assert err.value.key == key
    assert "\n" not in str(err.value)


def test_bad_files_are_one_line_errors(tmp_path):
    x, fields = sample_set()
    # no positions
    (tmp_path / "nox.csv").write_text("a,y\n1,2\n")
    _fails(tmp_path / "nox.csv", "no column for coordinate x")
    (tmp_path / "empty.csv").write_text("# nothing\n")
    _fails(tmp_path / "empty.csv", "empty CSV")
    (tmp_path / "header.csv").write_text("x,y\n")
    _fails(tmp_path / "header.csv", "without rows")
    write_pysph_hdf5(tmp_path / "noy.hdf5", {"fluid": {"x": x[:, 0]}})
    _fails(tmp_path / "noy.hdf5", r"every particle has y = 0 \(the file has no y\): a 1-D set, and dim is 2; use dim: 1", key="dim")
    np.savez(tmp_path / "plain.npz", x=x)
    _fails(tmp_path / "plain.npz", "not PySPH output")
    # not finite
    bad = x.copy()
    bad[7, 1] = np.nan
    write_csv(tmp_path / "nan.csv", bad, {})
    _fails(tmp_path / "nan.csv", "not finite numbers .the first: particle 7")
    bad[7, 1] = np.inf
    write_meshio(str(tmp_path / "inf.vtu"), bad, {})
    _fails(tmp_path / "inf.vtu", "not finite")
    # coincident
    same = x.copy()
    same[42] = same[17]
    write_pysph_npz(tmp_path / "same.npz", {"fluid": pysph_properties(same, {})})
    _fails(tmp_path / "same.npz", "particles 17 and 42 are at the same position")
    same = x.copy()
    same[42] = same[17] + [N_SIDE, 0.0]  # the same place once wrapped
    write_csv(tmp_path / "same.csv", same, {})
    _fails(tmp_path / "same.csv", "particles 17 and 42", box=BOX)
    # volumes
    write_csv(tmp_path / "v.csv", x, {"m": fields["m"], "rho": fields["rho"]})
    _fails(tmp_path / "v.csv", "no field vol for the volumes", key="volumes", volume_source="vol")
    _fails(tmp_path / "v.csv", "no field mass_b", key="volumes", volume_source="mass_b/rho")
    write_csv(tmp_path / "nom.csv", x, {"rho": fields["rho"]})
    _fails(tmp_path / "nom.csv", "no field m or mass", key="volumes", volume_source="m/rho")
    for value, what in ((0.0, "zero"), (-1.0, "negative"), (np.nan, "nan")):
        v = fields["vol"].copy()
        v[11] = value
        write_meshio(str(tmp_path / f"{what}.vtu"), x, {"vol": v})
        _fails(tmp_path / f"{what}.vtu", "1 not finite and positive .the first: particle 11", key="volumes",
               volume_source="vol")
    rho = fields["rho"].copy()
    rho[3] = 0.0
    write_pysph_hdf5(tmp_path / "rho0.hdf5", {"fluid": pysph_properties(x, {"m": fields["m"], "rho": rho})})
    _fails(tmp_path / "rho0.hdf5", "volumes m/rho: 1 not finite", key="volumes", volume_source="m/rho")
    write_vtk_polydata(tmp_path / "cut.vtk", x, fields)
    (tmp_path / "cut.vtk").write_bytes((tmp_path / "cut.vtk").read_bytes()[:900])
    _fails(tmp_path / "cut.vtk", "ends inside a data block")
    (tmp_path / "bad.vtp").write_text('<VTKFile type="UnstructuredGrid"></VTKFile>')
    _fails(tmp_path / "bad.vtp", "not a VTK PolyData file")
    (tmp_path / "cut.vtp").write_text('<VTKFile type="PolyData"><PolyData>')
    _fails(tmp_path / "cut.vtp", "not a readable VTK XML file")
    # not a file of any kind
    (tmp_path / "junk.vtu").write_text("junk")
    _fails(tmp_path / "junk.vtu", "meshio cannot read it")
    _fails(tmp_path / "absent.csv", "no such file")
    write_csv(tmp_path / "ok.csv", x, {})
    _fails(tmp_path / "ok.csv", "applies to PySPH files only", key="array", array="fluid")


def test_case_file_errors_name_the_key(tmp_path, write_case):
    x, fields = sample_set()
    write_csv(tmp_path / "p.csv", x, {"rho": fields["rho"]})
    case = load_case(write_case({"particles": {"kind": "file", "path": str(tmp_path / "p.csv"), "dim": 2,
                                               "spacing": 1.0, "volumes": "m/rho"}}))
    with pytest.raises(CaseError, match=r"\.yaml: particles\.volumes: .*no field m or mass"):
        check_particles(case)
    with pytest.raises(CaseError, match="particles.format: must be one of auto, pysph, meshio, csv"):
        load_case(write_case({"particles": {"kind": "file", "path": "p.csv", "dim": 2, "spacing": 1.0,
                                            "format": "xls"}}))
    case = load_case(write_case({"particles": {"kind": "file", "path": str(tmp_path / "p.csv"), "dim": 2,
                                               "spacing": 1.0, "format": "csv", "outside_box": "error"}}))
    assert case.particles.file_format == "csv" and case.particles.outside == "error"
    assert case.particles.volume_source == "uniform" and case.particles.volume == 1.0
    write_csv(tmp_path / "mr.csv", x, {"m": fields["m"], "rho": fields["rho"]})
    case = load_case(write_case({"particles": {"kind": "file", "path": str(tmp_path / "mr.csv"), "dim": 2,
                                               "spacing": 1.0, "volumes": "m/rho"}}))
    check_particles(case)  # per-particle volumes are assembled: m/ρ is accepted
    assert case.particles.uniform_volume is None
    np.testing.assert_allclose(case.particles.volumes(np.arange(100)),
                               (fields["m"] / fields["rho"])[case.particles.source_index], rtol=1e-15)


def test_symmetrised_matrix_has_the_spectrum_of_minus_L_with_volumes(files):
    """The matrix the assembly will build with per-particle volumes: S = D − V^½ G V^½ is
    symmetric and has the eigenvalues of −L = D − G diag(V); with V = δr^d it is Eq. (2)."""
    from conftest import dense_minus_laplacian

    _, _, paths = files
    p = FileParticles(paths["pysph-hdf5"], 2, 1.0, BOX, volume_source="m/rho")
    kernel = make_kernel("wendland-c2", 2, 2.0)
    x, v = p.positions(np.arange(100)), p.volumes(np.arange(100))
    minus_l, s = dense_symmetrised(kernel, x, v, p.box)
    np.testing.assert_allclose(s, s.T, atol=1e-15 * np.abs(s).max())
    ev_s = np.linalg.eigvalsh(s)
    ev_l = np.sort(np.linalg.eigvals(minus_l).real)
    np.testing.assert_allclose(ev_l, ev_s, atol=1e-11 * ev_s[-1])
    assert abs(ev_s[0]) < 1e-12 * ev_s[-1]  # the null vector V^½ 1
    uniform, _ = dense_symmetrised(kernel, x, np.ones(100), p.box)
    np.testing.assert_allclose(uniform, dense_minus_laplacian(kernel, x, 1.0, p.box), atol=1e-14)


def test_every_format_gives_the_same_kappa(files, tmp_path, write_case, comm):
    pytest.importorskip("petsc4py")
    from sph_slepc.pipeline import run_case

    from conftest import dense_minus_laplacian

    x, _, paths = files
    kappas, estimates = {}, {}
    for fmt, path in paths.items():
        case = load_case(write_case({
            "particles": {"kind": "file", "path": path, "dim": 2, "spacing": 1.0, "box": list(BOX)},
            "solve": {"tol": 1e-12}, "output": {"plots": False, "file": str(tmp_path / f"{fmt}.h5")},
        }))
        check_particles(case)
        res = run_case(case, comm, quiet=True)
        kappas[fmt] = res.condition_number
        estimates[fmt] = res.condition_number_error_estimate
    # the independent value: a dense eigensolve of the matrix of the positions written (all
    # pairs, all images), whatever the rank count; within the error estimate each run reports
    dense = np.linalg.eigvalsh(dense_minus_laplacian(make_kernel("wendland-c2", 2, 2.0), x, 1.0, BOX))
    exact = dense[-1] / dense[1]
    for fmt, kappa in kappas.items():
        assert abs(kappa / exact - 1) <= max(estimates[fmt], 1e-15), fmt
    ref = kappas["pysph-hdf5"]
    for fmt, kappa in kappas.items():
        assert kappa == pytest.approx(ref, rel=1e-12), fmt


def _m_over_rho_run(files, write_case, comm, solve: dict):
    """The PySPH file of ``files`` with volumes m/ρ run through the pipeline with ``solve``:
    (case, results, the eigenvalues of the dense S built independently (all pairs, all images;
    pinned: without row and column 0), the volumes)."""
    from sph_slepc.pipeline import run_case

    _, _, paths = files
    case = load_case(write_case({"particles": {"kind": "file", "path": paths["pysph-hdf5"], "dim": 2,
                                               "spacing": 1.0, "box": list(BOX), "volumes": "m/rho"},
                                 "solve": solve, "output": {"plots": False}}))
    res = run_case(case, comm, quiet=True)
    p = case.particles
    x, v = p.positions(np.arange(p.n_particles)), p.volumes(np.arange(p.n_particles))
    _, s = dense_symmetrised(make_kernel("wendland-c2", 2, 2.0), x, v, p.box)
    if solve.get("constant_mode") == "pin":
        s = s[1:, 1:]
    return case, res, np.linalg.eigvalsh(s), v


@pytest.mark.parametrize("constant_mode", ["deflate", "pin"])
def test_m_over_rho_volumes_through_the_pipeline_match_the_dense_symmetrised_matrix(files, write_case, comm,
                                                                                   constant_mode):
    """Per-particle volumes V = m/ρ: the distributed S = D − V^½ G V^½ against a dense solve of
    the same matrix built independently (all pairs, all images)."""
    case, res, dense, v = _m_over_rho_run(files, write_case, comm,
                                          {"spectrum": "full", "constant_mode": constant_mode})
    check_particles(case)
    assert case.particles.uniform_volume is None
    lam_min = dense[1] if constant_mode == "deflate" else dense[0]
    assert res.lambda_min == pytest.approx(lam_min, rel=1e-9)
    assert res.lambda_max == pytest.approx(dense[-1], rel=1e-9)
    np.testing.assert_allclose(res.eigenvalues, dense, atol=1e-10 * dense[-1])
    if comm.rank == 0:
        np.testing.assert_allclose(res.volumes, v)


@pytest.mark.parametrize("method,stored", [("gd-hypre", "gd/precond/hypre"), ("davidson-hypre", "davidson/hypre")])
@pytest.mark.parametrize("constant_mode", ["deflate", "pin"])
def test_m_over_rho_volumes_with_the_multigrid_of_the_truncated_matrix(files, write_case, comm, constant_mode,
                                                                        method, stored):
    """A Davidson λ_min on per-particle volumes: its multigrid is built from P_ρ of S (the pairs
    within ρ, D_a of those alone), while λ_min is S's, against a dense solve of the matrix built
    independently."""
    _, res, dense, _ = _m_over_rho_run(files, write_case, comm,
                                       {"tol": 1e-9, "lambda_min_method": method, "constant_mode": constant_mode})
    solve = res.solves["lambda_min"]
    assert solve["method"] == stored and 0 < solve["pc_matrix_nnz"] < res.nnz
    assert res.lambda_min == pytest.approx(dense[1] if constant_mode == "deflate" else dense[0], rel=1e-9)
