"""The Python API (``from sph_slepc import from_arrays, from_file, lattice, run``): the README's
example as written, and every way of giving particles against the command line's own path (a
file written with the same arrays and run through ``load_case``) or a dense eigensolve."""
import os
import re

import numpy as np
import pytest
from particle_files import write_pysph_hdf5, pysph_properties

import sph_slepc
from sph_slepc.kernels import make_kernel
from sph_slepc.operator.reference import dense_symmetrised

README = os.path.join(os.path.dirname(__file__), "..", "README.md")


def _readme_example() -> str:
    text = open(README, encoding="utf-8").read()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the README's Python API section has one python block"
    return blocks[0]


def test_readme_example_runs_as_written(capsys):
    """The example prints κ, λ_min with its estimate and the CG iterations; κ is checked against
    a dense eigensolve of the same particles, built here from the example's own variables."""
    scope = {}
    exec(compile(_readme_example(), "README.md", "exec"), scope)
    out = capsys.readouterr().out
    assert "condition number" in out
    result, x, dr = scope["result"], scope["x"], scope["dr"]
    kernel = make_kernel("wendland-c2", 2, 2.0, dr)
    _, S = dense_symmetrised(kernel, x, scope["volumes"], box=np.array([1.0, 1.0]))
    dense = np.linalg.eigvalsh(S)
    assert result.condition_number == pytest.approx(dense[-1] / dense[1], rel=1e-7)
    assert result.lambda_min.relative_error_estimate <= 1e-8
    assert set(result.preconditioned) == {"jacobi", "hypre"}
    assert result.preconditioned["hypre"]["cg_iterations"] < result.preconditioned["jacobi"]["cg_iterations"]


def _jittered(n: int, dr: float, seed: int = 3):
    rng = np.random.default_rng(seed)
    cells = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
    x = (cells + 0.5 + 0.3 * rng.uniform(-0.5, 0.5, cells.shape)) * dr
    return x, dr**2 * rng.uniform(0.9, 1.1, len(x))


def test_arrays_run_as_the_same_particles_in_a_file(tmp_path, comm, write_case):
    """from_arrays on ``comm`` gives the λ's of the command line's path on a PySPH file of the
    same arrays (load_case + run_case), to rounding, on any number of ranks."""
    from sph_slepc.config import check_particles, load_case
    from sph_slepc.pipeline import run_case

    x, v = _jittered(12, 1 / 12)
    path = tmp_path / "same.hdf5"
    write_pysph_hdf5(path, {"fluid": pysph_properties(x, {"m": v * 1000.0, "rho": np.full(len(x), 1000.0)})})
    case = load_case(write_case({"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1 / 12,
                                               "box": [1.0, 1.0], "volumes": "m/rho"},
                                 "solve": {"tol": 1e-10}, "output": {"file": str(tmp_path / "r.h5")}}))
    check_particles(case)
    by_file = run_case(case, comm, quiet=True)
    mine = sph_slepc.run(sph_slepc.from_arrays(x, spacing=1 / 12, box=[1.0, 1.0], volumes=v), comm=comm, tol=1e-10)
    assert mine.n_particles == by_file.n_particles == len(x)
    assert mine.lambda_min.value == pytest.approx(by_file.lambda_min, rel=1e-12)
    assert mine.lambda_max.value == pytest.approx(by_file.lambda_max, rel=1e-12)
    assert mine.condition_number == pytest.approx(by_file.condition_number, rel=1e-12)
    assert mine.results.mpi_size == comm.size


def test_a_lattice_against_its_exact_theory():
    """κ of the paper's 10 × 10 lattice against Eq. (20)'s value (docs/findings.md: 4.81077005460868)."""
    r = sph_slepc.run(sph_slepc.lattice(2, 10), tol=1e-10)
    assert r.condition_number == pytest.approx(4.81077005460868, rel=1e-12)
    assert r.theory["condition_number_exact"] == pytest.approx(4.81077005460868, rel=1e-12)


def test_theory_alone_and_the_full_spectrum():
    r = sph_slepc.run(sph_slepc.lattice(2, 10), extremes=False)
    assert r.values_from == "theory" and r.lambda_min is None
    assert r.condition_number == pytest.approx(4.81077005460868, rel=1e-12)
    x, v = _jittered(6, 1 / 6)
    full = sph_slepc.run(sph_slepc.from_arrays(x, spacing=1 / 6, box=[1.0, 1.0], volumes=v), extremes=False,
                         spectrum="full")
    _, S = dense_symmetrised(make_kernel("wendland-c2", 2, 2.0, 1 / 6), x, v, box=np.array([1.0, 1.0]))
    np.testing.assert_allclose(full.eigenvalues, np.linalg.eigvalsh(S), atol=1e-9 * np.abs(full.eigenvalues).max())


def test_walls_given_as_arrays_are_a_files_wall_particles(tmp_path, comm, write_case):
    """Extrapolated walls from wall_positions: the run of a CSV file whose field flags the same
    wall particles (walls: {model: extrapolated, field, values})."""
    from sph_slepc.config import check_particles, load_case
    from sph_slepc.pipeline import run_case

    n, dr = 8, 1 / 8
    cells = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
    fluid = (cells + 0.5) * dr
    ring = np.stack(np.meshgrid(np.arange(-2, n + 2), np.arange(-2, n + 2), indexing="ij"), -1).reshape(-1, 2)
    ring = ring[(ring < 0).any(1) | (ring >= n).any(1)]
    wall = (ring + 0.5) * dr
    path = tmp_path / "walls.csv"
    rows, flag = np.concatenate([fluid, wall]), np.r_[np.zeros(len(fluid)), np.ones(len(wall))]
    np.savetxt(path, np.column_stack([rows, flag]), delimiter=",", header="x,y,kind", comments="")  # each rank's tmp_path
    case = load_case(write_case({"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": dr,
                                               "box": [1.0, 1.0], "walls": {"model": "extrapolated", "field": "kind",
                                                                            "values": [1]}},
                                 "solve": {"tol": 1e-8}, "output": {"file": str(tmp_path / "r.h5")}}))
    check_particles(case)
    by_file = run_case(case, comm, quiet=True)
    mine = sph_slepc.run(sph_slepc.from_arrays(fluid, dr, box=[1.0, 1.0], walls="extrapolated", wall_positions=wall),
                         comm=comm, tol=1e-8)
    assert not mine.results.symmetric
    assert mine.condition_number == pytest.approx(by_file.condition_number, rel=1e-10)
    assert mine.condition_number_2 == pytest.approx(by_file.condition_number_2, rel=1e-10)


def test_bad_input_is_a_one_line_case_error():
    x, _ = _jittered(6, 1 / 6)
    with pytest.raises(sph_slepc.CaseError, match=r"solve.tols: unknown key; did you mean tol\?"):
        sph_slepc.run(sph_slepc.from_arrays(x, 1 / 6, box=[1.0, 1.0]), tols=1e-8)
    with pytest.raises(sph_slepc.CaseError, match=r"positions: an \(N, d\) array"):
        sph_slepc.from_arrays(np.zeros((4, 5)), 0.1)
    with pytest.raises(sph_slepc.CaseError, match="particles 0 and 1 are at the same position"):
        sph_slepc.run(sph_slepc.from_arrays(np.zeros((2, 2)), 0.1))
    with pytest.raises(sph_slepc.CaseError, match="no such file"):
        sph_slepc.run(sph_slepc.from_file("no/such/file.hdf5", dim=2, spacing=0.1))
    with pytest.raises(sph_slepc.CaseError, match="particles: from_arrays"):
        sph_slepc.run(x)
    assert issubclass(sph_slepc.NotConvergedError, RuntimeError)


def test_a_series_from_arrays_is_warm_started_and_each_snapshot_its_own_dense_kappa(comm):
    """Three snapshots of a periodic 12 × 12 set (jittered, then moved by a smooth shear a little
    each time), named by ``identity`` in a different order in each: ``run_series`` starts the
    second from the first's eigenvectors and the third from both (warm_started 0, 1, 2), and
    each κ is the dense eigensolve's of the test's own −L."""
    n, kernel = 12, make_kernel("wendland-c2", 2, 2.0, 1.0)
    rng = np.random.default_rng(5)
    cells = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) + 0.5
    cells += rng.uniform(-0.2, 0.2, cells.shape)
    snapshots, references = [], []
    for k in range(3):
        x = cells.copy()
        x[:, 0] += 0.05 * k * np.sin(2 * np.pi * x[:, 1] / n)
        x = np.mod(x, n)
        order = rng.permutation(len(x))
        snapshots.append(sph_slepc.from_arrays(x[order], spacing=1.0, box=[n, n], identity=order))
        from sph_slepc.operator.reference import dense_minus_laplacian

        values = np.linalg.eigvalsh(dense_minus_laplacian(kernel, x, 1.0, box=np.array([n, n], float)))
        references.append(values[-1] / values[1])
    results = sph_slepc.run_series(iter(snapshots), "wendland-c2", 2.0, comm=comm, tol=1e-10)
    assert [r.warm_started for r in results] == [0, 1, 2]
    for r, kappa in zip(results, references):
        assert r.condition_number == pytest.approx(kappa, rel=1e-8)
        assert r.condition_number_error_estimate < 1e-9
        assert r.kappa_lower_bound <= r.condition_number and r.n_detached == 0
