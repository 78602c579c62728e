"""Warm starts for a series of snapshots (``solve/warm.py``, ``run_case(warm=..., carry=True)``):
the mapping of one snapshot's particles onto the next's (by identity, by position, with a
different N) against hand-made references; the particle files' identities; warm-started runs
against dense eigensolves and against cold runs (the same λ's within the error estimates, tol
met), the same on 1 and 2 ranks."""
import numpy as np
import pytest
from particle_files import pysph_properties, write_csv, write_pysph_hdf5, write_vtp

from sph_slepc.particles import FileParticles, Lattice, TaylorGreenParticles
from sph_slepc.solve.warm import (
    Carried,
    extrapolated,
    fields_of,
    previous_index,
    residual_weighted,
    start_vectors,
    unique_identity,
)


# -- the mapping --------------------------------------------------------------------------------
def test_identity_maps_each_particle_to_its_previous_self_wherever_it_moved():
    previous = Carried(positions=np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5]]),
                       identity=np.array([10, 11, 12, 13]))
    # the same particles in another order, far from where they were (identity wins over position)
    positions = np.array([[1.5, 1.5], [0.5, 0.5], [1.4, 0.6], [0.5, 1.5]])
    mapping = previous_index(previous, positions, identity=np.array([12, 10, 13, 11]))
    assert mapping.index.tolist() == [2, 0, 3, 1]
    assert (mapping.by_identity, mapping.by_position) == (4, 0)


def test_a_new_particle_takes_its_nearest_previous_neighbour():
    previous = Carried(positions=np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]]), identity=np.array([1, 2, 3]))
    # inflow: id 7 is new, at (1.45, 0.7): nearest to the previous particle 1 (id 2)
    positions = np.array([[0.5, 1.5], [1.45, 0.7], [0.5, 0.5], [1.5, 0.5]])
    mapping = previous_index(previous, positions, identity=np.array([3, 7, 1, 2]))
    assert mapping.index.tolist() == [2, 1, 0, 1]
    assert (mapping.by_identity, mapping.by_position) == (3, 1)
    assert mapping.max_distance == pytest.approx(np.hypot(0.05, 0.2))


def test_without_identity_the_nearest_previous_particle_answers():
    old = Lattice(2, 6).positions(np.arange(36))  # sites (k + ½) δr
    rng = np.random.default_rng(3)
    origin = rng.permutation(36)  # each new particle moved from the site origin[i] by under 0.3 δr
    new = old[origin] + rng.uniform(-0.3, 0.3, (36, 2))
    mapping = previous_index(Carried(positions=old), new)
    assert mapping.index.tolist() == origin.tolist()
    assert (mapping.by_identity, mapping.by_position) == (0, 36)


def test_position_uses_the_minimum_image_in_the_same_periodic_box():
    box = np.array([10.0, 10.0])
    previous = Carried(positions=np.array([[0.05, 5.0], [5.0, 5.0], [9.0, 5.0]]), box=box)
    new = np.array([[9.95, 5.0]])  # 0.1 from particle 0 across x = 0, 0.95 from particle 2
    assert previous_index(previous, new, box=box).index.tolist() == [0]
    assert previous_index(previous, new, box=None).index.tolist() == [2]  # no box: no image


def test_fewer_and_more_particles():
    previous = Carried(positions=np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]),
                       identity=np.array([0, 1, 2, 3]))
    fewer = previous_index(previous, np.array([[3.1, 0.0], [1.0, 0.1]]), identity=np.array([3, 1]))
    assert fewer.index.tolist() == [3, 1]
    more = previous_index(previous, np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [3.8, 0.0],
                                              [-0.4, 0.0]]), identity=np.array([0, 1, 2, 3, 4, 5]))
    assert more.index.tolist() == [0, 1, 2, 3, 3, 0]


def test_an_identity_that_is_not_one_is_ignored():
    assert unique_identity(np.array([1.0, 2.0, 2.0])) is None  # repeated
    assert unique_identity(np.array([1.0, 2.5])) is None  # not integers
    assert unique_identity(None) is None
    assert unique_identity(np.array([4.0, 2.0])).tolist() == [4, 2]
    previous = Carried(positions=np.array([[0.0, 0.0], [1.0, 0.0]]), identity=np.array([5, 5]))
    mapping = previous_index(previous, np.array([[0.9, 0.0], [0.1, 0.0]]), identity=np.array([5, 6]))
    assert mapping.index.tolist() == [1, 0] and mapping.by_position == 2


def test_fields_are_the_vectors_over_the_square_root_of_the_volumes_and_back():
    """With per-particle volumes the operator is S = V^½ (−L) V^-½: its eigenvector y is V^½ p,
    and the field p is what carries over; removed rows (Dirichlet, pinned) are 0."""
    volumes = np.array([1.0, 4.0, 9.0, 16.0])
    kept = np.array([True, False, True, True])
    y = np.array([[2.0, 1.0], [6.0, 3.0], [8.0, 4.0]])  # the kept rows' two vectors
    p = fields_of(y, kept, np.sqrt(volumes))
    assert np.array_equal(p, [[2.0, 1.0], [0.0, 0.0], [2.0, 1.0], [2.0, 1.0]])
    carried = Carried(positions=np.zeros((4, 1)), fields={"lambda_min": p})
    mapping = previous_index(Carried(positions=np.arange(4.0)[:, None]), np.array([[3.1], [0.2], [2.0]]))
    new_volumes = np.array([0.25, 1.0, 4.0])
    start = start_vectors(carried, "lambda_min", mapping, np.array([0, 2]), np.sqrt(new_volumes[[0, 2]]))
    assert np.array_equal(start, [[1.0, 0.5], [4.0, 2.0]])  # p of particles 3 and 2, times V'^½
    assert start_vectors(carried, "lambda_max", mapping, np.array([0]), None) is None


def test_the_extrapolation_in_time_is_second_order_and_blind_to_the_sign_of_an_eigenvector():
    """y(t) = (cos t, sin t): 2 y(t₁) − y(t₀) misses y(t₂) by O(Δt²) where y(t₁) alone misses by
    O(Δt); a sign flipped between snapshots is undone."""
    y = lambda t: np.array([np.cos(t), np.sin(t)])  # noqa: E731
    dt = 1e-2
    dot = lambda a, b: float(a @ b)  # noqa: E731
    error = np.linalg.norm(extrapolated(y(dt), y(0.0), dot) - y(2 * dt))
    assert error == pytest.approx(dt * dt, rel=1e-3)  # |y''| Δt² = Δt² on the unit circle
    assert np.linalg.norm(y(dt) - y(2 * dt)) == pytest.approx(dt, rel=1e-3)
    assert np.allclose(extrapolated(y(dt), -y(0.0), dot), extrapolated(y(dt), y(0.0), dot))


def test_a_single_start_weights_each_vector_by_the_inverse_of_its_residual():
    columns = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    start = residual_weighted(columns, np.array([1e-6, 1e-2, 1e-3]))
    assert np.allclose(start, [1.0, 1e-4, 1e-3])
    assert np.allclose(residual_weighted(columns[:, :1], np.array([0.3])), [1.0, 0.0, 0.0])


# -- the identities of particle files ------------------------------------------------------------
def _moved_set(n=8, seed=2):
    x = Lattice(2, n, jitter=0.3, seed=seed).positions(np.arange(n * n))
    ids = 1000 + 7 * np.arange(n * n)  # the reference: particle k of the file written has id 1000 + 7k
    return x, ids


def _read_identity(path, box=None):
    p = FileParticles(str(path), 2, 1.0, box)
    x = p.positions(np.arange(p.n_particles))
    return x, p.identity


@pytest.mark.parametrize("fmt", ["pysph", "csv", "vtp"])
def test_files_give_each_particle_its_identity_in_global_order(tmp_path, fmt):
    x, ids = _moved_set()
    if fmt == "pysph":
        path = tmp_path / "s.hdf5"
        write_pysph_hdf5(path, {"fluid": pysph_properties(x, {"gid": ids})})
    elif fmt == "csv":  # DualSPHysics' CSV: Idp
        path = tmp_path / "s.csv"
        write_csv(path, x, {"Idp": ids}, sep=";")
    else:  # SPHinXsys' VTP
        path = tmp_path / "s.vtp"
        write_vtp(path, x, {"OriginalParticle_ID": ids})
    read_x, identity = _read_identity(path)
    assert identity is not None and identity.dtype == np.int64
    # the particle at each global index has the id its position was written with
    row = {tuple(r): k for k, r in enumerate(x)}
    assert identity.tolist() == [1000 + 7 * row[tuple(r)] for r in read_x]


def test_files_without_a_usable_identity_have_none(tmp_path):
    x, _ = _moved_set()
    write_pysph_hdf5(tmp_path / "a.hdf5", {"fluid": pysph_properties(x, {"m": np.ones(len(x))})})
    write_pysph_hdf5(tmp_path / "b.hdf5", {"fluid": pysph_properties(x, {"gid": np.zeros(len(x))})})
    assert _read_identity(tmp_path / "a.hdf5")[1] is None
    assert _read_identity(tmp_path / "b.hdf5")[1] is None  # every gid 0: not an identity


def test_generated_sets_are_named_by_their_starting_site():
    a, b = TaylorGreenParticles(12, time=0.1), TaylorGreenParticles(12, time=0.2)
    for tg in (a, b):
        assert sorted(tg.identity.tolist()) == list(range(144))
    # the same identity is the same particle: the flow (|u| ≤ U) moved it by at most U Δt = 0.1 L
    d = a.positions(np.arange(144))[np.argsort(a.identity)] - b.positions(np.arange(144))[np.argsort(b.identity)]
    d -= 12.0 * np.round(d / 12.0)
    assert np.sqrt((d * d).sum(1)).max() <= 0.1 * 12.0 + 1e-9
    assert Lattice(2, 12).identity is None


# -- warm-started runs against dense eigensolves -------------------------------------------------
N_TG = 20
TOL = 1e-8


def _snapshot(folder, k, t, write_gid=True, volumes=False, drop=0):
    """A Taylor–Green snapshot at time t (N_TG² particles, the last ``drop`` of them by identity left
    out: outflow) as a PySPH file in a shuffled order, with gid, and with masses and densities
    (per-particle volumes m/ρ) when asked; its case file's data."""
    tg = TaylorGreenParticles(N_TG, time=t)
    x, ids = tg.positions(np.arange(tg.n_particles)), tg.identity
    keep = ids < N_TG**2 - drop
    x, ids = x[keep], ids[keep]
    order = np.random.default_rng(k).permutation(len(x))
    x, ids = x[order], ids[order]
    fields = {"gid": ids} if write_gid else {}
    if volumes:  # a smooth density, the same function of position at every time
        rho = 1000.0 * (1.0 + 0.1 * np.sin(2 * np.pi * x[:, 0] / N_TG) * np.cos(2 * np.pi * x[:, 1] / N_TG))
        fields.update(m=np.full(len(x), 1000.0), rho=rho)
    path = folder / f"snap{k}.hdf5"
    write_pysph_hdf5(path, {"fluid": pysph_properties(x, fields)})
    return {"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0,
                          "box": [float(N_TG), float(N_TG)], "volumes": "m/rho" if volumes else "uniform"},
            "solve": {"tol": TOL}, "output": {"file": str(folder / f"r{k}.h5"), "plots": False}}


def _dense_extremes(case):
    """λ_min (past the null vector) and λ_max of the dense matrix the case solves (all pairs)."""
    from particle_files import dense_symmetrised

    from sph_slepc.kernels import make_kernel
    from sph_slepc.operator.reference import dense_minus_laplacian

    p = case.particles
    kernel = make_kernel(case.kernel.name, 2, case.kernel.h_over_dr, p.spacing)
    x = p.positions(np.arange(p.n_particles))
    if p.uniform_volume is None:
        a = dense_symmetrised(kernel, x, p.volumes(np.arange(p.n_particles)), p.box)[1]
    else:
        a = dense_minus_laplacian(kernel, x, p.volume, p.box)
    values = np.linalg.eigvalsh(a)
    return values[1], values[-1]


def _check_against_dense(results, case):
    lam_min, lam_max = _dense_extremes(case)
    for name, exact in (("lambda_min", lam_min), ("lambda_max", lam_max)):
        s = results.solves[name]
        assert s["relative_error_estimate"] <= TOL
        assert abs(s["value"] - exact) <= s["error_estimate"] + 64 * np.finfo(float).eps * lam_max, name


def _same_on_every_rank(comm, carried):
    digest = [carried.positions.sum(), *(f.sum() for f in carried.fields.values()),
              *np.concatenate([np.atleast_1d(v) for v in carried.values.values()])]
    assert all(np.array_equal(d, digest) for d in comm.allgather(digest))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = tmp_path_factory.mktemp("warm") if comm.rank == 0 else None
    import pathlib

    return pathlib.Path(comm.bcast(str(path) if path else None, root=0))


@pytest.mark.parametrize("lambda_min_method", ["davidson-hypre", "krylovschur"])
def test_a_warm_run_by_identity_meets_tol_against_dense(comm, write_case, folder, lambda_min_method):
    from sph_slepc.config import load_case
    from sph_slepc.pipeline import run_case

    data = []
    if comm.rank == 0:
        data = [_snapshot(folder, 10 * k + len(lambda_min_method), 0.5 + 0.01 * k) for k in range(3)]
    data = comm.bcast(data, root=0)
    previous = None
    for k, d in enumerate(data):
        d["solve"]["lambda_min_method"] = lambda_min_method
        case = load_case(write_case(d))
        results = run_case(case, comm, quiet=True, warm=previous, carry=True)
        assert ("warm_start" in results.timings) == (k > 0)
        assert results.warm_started == min(k, 2)  # 0.01 L/U apart: well under a δr; from 2 once there are 2
        assert (previous is not None and previous.earlier is not None) == (k == 2)
        _check_against_dense(results, case)
        _same_on_every_rank(comm, results.carried)
        previous = results.carried
        assert previous.fields["lambda_min"].shape[0] == case.particles.n_particles
        if lambda_min_method == "davidson-hypre":  # the lowest shell's 4 and the loose fifth
            assert previous.fields["lambda_min"].shape[1] == 5
            # snapshot 0's hierarchy serves them all; its rows are snapshot 0's particles, each named by
            # this snapshot's index of the same identity
            assert results.solves["lambda_min"]["pc_age"] == k
            hierarchy = previous.preconditioner
            if k == 0:
                first_identity = case.particles.identity[hierarchy.rows]
            assert np.array_equal(case.particles.identity[hierarchy.rows], first_identity)
        else:
            assert results.solves["lambda_min"]["pc_age"] == -1 and previous.preconditioner is None


def test_the_reused_hierarchy_is_applied_in_its_own_rows_order(comm):
    """Πᵀ K_old⁻¹ Π: a vector of the new rows is put in the old rows' order, the old V-cycle applied
    there and the result put back (the reference permutes by NumPy on the gathered vectors)."""
    from petsc4py import PETSc

    from sph_slepc.solve.petsc.reuse import CarriedPreconditioner, permutation_to_previous, permuted_ksp

    n = 30
    rng = np.random.default_rng(5)
    a = np.diag(4.0 + np.arange(n)) - np.diag(np.ones(n - 1), 1) - np.diag(np.ones(n - 1), -1)
    start, end = PETSc.Vec().createMPI(n, comm=comm).getOwnershipRange()

    def matrix(dense):
        m = PETSc.Mat().createAIJ((n, n), comm=comm)
        m.setUp()
        for i in range(start, end):
            m.setValues(i, np.arange(n, dtype=PETSc.IntType), dense[i])
        m.assemble()
        return m

    old_mat = matrix(a)
    ksp = PETSc.KSP().create(comm=comm)
    ksp.setType("preonly")
    ksp.getPC().setType("jacobi")
    ksp.setOperators(old_mat, old_mat)
    ksp.setUp()
    rows = rng.permutation(n)  # the old operator's rows are these particles
    index = rng.permutation(n)  # each new row's previous particle
    to_previous = permutation_to_previous(rows, n, index)
    assert np.array_equal(rows[to_previous], index)
    new_mat = matrix(a)
    reused = permuted_ksp(CarriedPreconditioner(ksp, rows, comm.size), new_mat, to_previous)
    r = rng.standard_normal(n)
    x, y = new_mat.createVecs()
    x.setArray(r[start:end])
    reused.solve(x, y)
    old_order = np.empty(n)
    old_order[to_previous] = r  # Π r
    expected = (old_order / np.diag(a))[to_previous]  # Πᵀ K_old⁻¹ Π r, K_old: old_mat's diagonal
    assert np.allclose(np.concatenate(comm.allgather(y.getArray())), expected, rtol=1e-14)
    assert permutation_to_previous(rows, n, index[:-1]) is None  # N changed
    assert permutation_to_previous(rows, n, np.r_[index[:-1], index[0]]) is None  # two rows on one


def test_a_warm_run_by_position_with_volumes_and_outflow_meets_tol_against_dense(comm, write_case, folder):
    """No gid (every particle mapped to its nearest previous one), per-particle volumes (S, the
    fields carried as V^-½ y), and 25 particles fewer in the second snapshot."""
    from sph_slepc.config import load_case
    from sph_slepc.pipeline import run_case

    data = []
    if comm.rank == 0:
        data = [_snapshot(folder, 100 + k, 0.5 + 0.01 * k, write_gid=False, volumes=True, drop=25 * k)
                for k in range(2)]
    data = comm.bcast(data, root=0)
    cases = [load_case(write_case(d)) for d in data]
    first = run_case(cases[0], comm, quiet=True, carry=True)
    assert first.carried.identity is None
    warm = run_case(cases[1], comm, quiet=True, warm=first.carried)
    assert cases[1].particles.n_particles == N_TG**2 - 25 and "warm_start" in warm.timings
    assert warm.carried is None and "carry" not in warm.timings  # a run that hands nothing on pays nothing
    assert warm.solves["lambda_min"]["pc_age"] <= 0  # matched by position: its own hierarchy, if any
    _check_against_dense(warm, cases[1])
    cold = run_case(cases[1], comm, quiet=True)
    for name in ("lambda_min", "lambda_max"):  # the same λ within the two estimates
        a, b = warm.solves[name], cold.solves[name]
        assert abs(a["value"] - b["value"]) <= a["error_estimate"] + b["error_estimate"]


def _mean_move(a, b, box):
    """The mean minimum-image displacement between two snapshots' particles of one gid (the test's own)."""
    import h5py

    def by_gid(path):
        with h5py.File(path, "r") as f:
            arrays = f["particles/fluid/arrays"]
            x, gid = np.c_[arrays["x"][()], arrays["y"][()]], arrays["gid"][()]
        return x[np.argsort(gid)]

    d = by_gid(b) - by_gid(a)
    d -= box * np.round(d / box)
    return float(np.mean(np.hypot(d[:, 0], d[:, 1])))


def test_particles_that_moved_more_than_a_spacing_start_cold(comm, write_case, folder):
    """Snapshots far apart (the particles moved more than MAX_MEAN_DISPLACEMENT δr on average): the
    previous modes are not used and the hierarchy is rebuilt; the values still meet tol."""
    from sph_slepc.config import load_case
    from sph_slepc.pipeline import run_case
    from sph_slepc.solve.warm import MAX_MEAN_DISPLACEMENT

    data = []
    if comm.rank == 0:
        data = [_snapshot(folder, 90 + k, t) for k, t in enumerate((0.5, 0.51, 1.1))]
    data = comm.bcast(data, root=0)
    box = float(N_TG)
    near = _mean_move(data[0]["particles"]["path"], data[1]["particles"]["path"], box)
    far = _mean_move(data[1]["particles"]["path"], data[2]["particles"]["path"], box)
    assert near < MAX_MEAN_DISPLACEMENT < far
    previous, started = None, []
    for d in data:
        d["solve"]["lambda_min_method"] = "davidson-hypre"  # the method that carries its hierarchy
        case = load_case(write_case(d))
        results = run_case(case, comm, quiet=True, warm=previous, carry=True)
        _check_against_dense(results, case)
        started.append((results.warm_started, results.solves["lambda_min"]["pc_age"]))
        previous = results.carried
    assert started == [(0, 0), (1, 1), (0, 0)]  # the last: cold, its own hierarchy


# -- λ_max of a separated top: the top two values from the top two vectors ----------------------
def test_a_top_counts_as_separated_only_with_two_values_a_hundred_tol_apart():
    from sph_slepc.solve.warm import SEPARATED_TOP, separated_top, top_left_separated

    assert SEPARATED_TOP == 100.0
    assert separated_top([10.0, 9.998], 1e-6)  # 2e-4 apart, relative: 200 tol
    assert not separated_top([10.0, 9.9999], 1e-6)  # 1e-5 apart: 10 tol
    assert separated_top([10.0, 9.9999, 9.0], 1e-8)  # 1 000 tol
    assert not separated_top([10.0], 1e-8) and not separated_top([10.0, np.nan], 1e-8)
    # kept: still 2e-3 apart, the largest moved 1e-3 of a previous gap of 3e-3
    assert top_left_separated((10.0, 9.97), (10.01, 9.99), 1e-8) == ""
    assert "no longer separated" in top_left_separated((10.0, 9.97), (10.0, 10.0 - 1e-8), 1e-8)
    assert "moved" in top_left_separated((10.0, 9.97), (10.02, 9.99), 1e-8)  # 0.02 > half of 0.03


def _jittered_snapshot(folder, k, shift):
    """A jittered 20 × 20 periodic set (0.3 δr, no symmetry left at the top of its spectrum) moved by
    ``shift`` times a smooth periodic field, as a PySPH file with gid in a shuffled order."""
    x0 = Lattice(2, N_TG, jitter=0.3, seed=11).positions(np.arange(N_TG**2))
    phase = 2 * np.pi * x0 / N_TG
    x = np.mod(x0 + shift * np.c_[np.sin(phase[:, 1]), np.cos(phase[:, 0])], N_TG)
    ids = np.arange(N_TG**2)
    order = np.random.default_rng(200 + k).permutation(len(x))
    path = folder / f"jittered{k}.hdf5"
    write_pysph_hdf5(path, {"fluid": pysph_properties(x[order], {"gid": ids[order]})})
    return {"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0,
                          "box": [float(N_TG), float(N_TG)]},
            "solve": {"tol": TOL}, "output": {"file": str(folder / f"rj{k}.h5"), "plots": False}}


def test_a_separated_top_is_solved_for_two_values_and_a_changed_one_again_for_three(comm, write_case, folder):
    """A file's set (λ_max certified by its residual alone): once the previous snapshot's top two
    values are separated, λ_max is solved for those two from their two vectors, and meets tol
    against the dense eigensolve; a previous top that claims a gap the new one does not have (the
    largest value would have moved by more than half of it) is refused and solved again as cold."""
    from dataclasses import replace

    from sph_slepc.config import load_case
    from sph_slepc.pipeline import run_case

    data = []
    if comm.rank == 0:
        data = [_jittered_snapshot(folder, k, 0.02 * k) for k in range(3)]
    data = comm.bcast(data, root=0)
    cases = [load_case(write_case(d)) for d in data]
    previous, runs = None, []
    for case in cases:
        results = run_case(case, comm, quiet=True, warm=previous, carry=True)
        _check_against_dense(results, case)
        _same_on_every_rank(comm, results.carried)
        runs.append(results.solves["lambda_max"])
        previous = results.carried
    assert [r["reduced"] for r in runs] == [False, True, True]
    assert [r["n_converged"] >= n for r, n in zip(runs, (3, 2, 2))] == [True] * 3
    assert previous.fields["lambda_max"].shape[1] == len(runs[-1]["ritz_values"]) >= 2
    top = runs[-1]["ritz_values"]
    assert (top[0] - top[1]) / top[0] > 100 * TOL  # what let the solve be reduced

    def rerun(values):
        carried = replace(previous, values={**previous.values, "lambda_max": np.asarray(values)})
        results = run_case(cases[2], comm, quiet=True, warm=carried)
        _check_against_dense(results, cases[2])
        return results.solves["lambda_max"]

    v0 = top[0]
    moved = rerun([1.5 * v0, 1.4 * v0])  # separated, but 0.5 v0 away: refused, solved for 3
    assert not moved["reduced"] and moved["n_converged"] >= 3
    plateau = rerun([v0, v0 * (1 - TOL)])  # a plateau before: not tried
    assert not plateau["reduced"] and plateau["n_converged"] >= 3
