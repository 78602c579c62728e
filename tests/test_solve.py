"""The distributed pipeline against the exact spectrum (20) and against dense eigensolves of
independently assembled matrices; the same on 1 and 2 ranks."""
import numpy as np
import pytest
from conftest import brute_force_case, brute_force_operator

from sph_slepc.config import load_case

petsc = pytest.importorskip("petsc4py")
from mpi4py import MPI  # noqa: E402

from sph_slepc import theory  # noqa: E402
from sph_slepc.kernels import make_kernel  # noqa: E402
from sph_slepc.pipeline import run_case  # noqa: E402
from sph_slepc.solve.petsc.eigen import NotConvergedError  # noqa: E402


def lattice_case(dim, n, h=2.0, kernel="wendland-c2", **particles):
    return {
        "particles": {"kind": "lattice", "dim": dim, "n": n, **particles},
        "kernel": {"name": kernel, "h_over_dr": h},
        "solve": {"spectrum": "full"},
        "output": {"plots": False},
    }


def run(write_case, data, comm, **kw):
    case = load_case(write_case(data))
    return case, run_case(case, comm, quiet=True, **kw)


PERIODIC = [(1, 40, 2.0, "wendland-c2"), (2, 16, 2.0, "wendland-c2"), (2, 11, 1.5, "quintic-spline"),
            (3, 8, 1.5, "wendland-c4"), (2, 4, 2.0, "wendland-c2"), (3, 6, 1.0, "gaussian")]


@pytest.mark.parametrize("dim,n,h,kernel", PERIODIC)
def test_periodic_lattice_matches_the_exact_spectrum(write_case, comm, dim, n, h, kernel):
    case, res = run(write_case, lattice_case(dim, n, h, kernel), comm)
    exact = theory.exact_spectrum(make_kernel(kernel, dim, h), case.particles)
    nonzero = exact[np.abs(exact) > 1e-9 * exact[-1]]
    assert res.n_components == 1
    assert res.lambda_min == pytest.approx(nonzero[0], rel=1e-8)
    assert res.lambda_max == pytest.approx(exact[-1], rel=1e-8)
    assert res.condition_number == pytest.approx(exact[-1] / nonzero[0], rel=1e-8)
    assert len(res.eigenvalues) == n**dim
    np.testing.assert_allclose(res.eigenvalues, exact, rtol=0, atol=1e-9 * exact[-1])
    # the pipeline adds the same theory beside its numbers
    assert res.theory["lambda_min_exact"] == pytest.approx(nonzero[0], rel=1e-12)
    np.testing.assert_allclose(res.eigenvalues_exact, exact)
    for name, exact_value in (("lambda_min", nonzero[0]), ("lambda_max", exact[-1])):
        s = res.solves[name]
        # λ_max by Lanczos on a perfect lattice with a Wendland kernel only (solve.methods)
        top = "lanczos" if kernel.startswith("wendland") else "krylovschur/shift"
        assert s["method"] == {"lambda_min": "krylovschur/shift", "lambda_max": top}[name]
        assert s["iterations"] >= 1 and s["tol"] == 1e-10
        assert s["converged_reason"] in ("CONVERGED_TOL", "CONVERGED_USER", "CONVERGED_ERROR_ESTIMATE")
        # the error asked for is delivered, and the estimate stored beside it bounds the error
        error = abs(s["value"] / exact_value - 1)
        assert error <= s["tol"] and s["relative_error_estimate"] <= s["tol"]
        assert error <= max(s["relative_error_estimate"], 1e-15)


@pytest.mark.parametrize("dim,n,packing", [(2, 6, "hexagonal"), (3, 4, "bcc"), (3, 3, "fcc"), (2, 12, "cubic")])
def test_numerical_and_exact_spectra_check_each_other(write_case, comm, dim, n, packing):
    """Eq. (20) against the PETSc matrix for every packing, values and multiplicities."""
    case, res = run(write_case, lattice_case(dim, n, packing=packing), comm)
    kernel = make_kernel("wendland-c2", dim, 2.0)
    exact = theory.exact_spectrum(kernel, case.particles)
    np.testing.assert_allclose(res.eigenvalues, exact, rtol=0, atol=1e-10 * exact[-1])
    assert res.condition_number == pytest.approx(exact[-1] / exact[1], rel=1e-8)
    distinct = theory.exact_distinct(kernel, case.particles)
    values, multiplicities = theory.distinct_values(res.eigenvalues, rtol=1e-9, atol=1e-9 * exact[-1])
    np.testing.assert_array_equal(multiplicities, distinct.multiplicities)
    np.testing.assert_allclose(values, distinct.values, rtol=0, atol=1e-10 * exact[-1])


@pytest.mark.parametrize("particles", [
    {"periodic": False},
    {"periodic": True, "jitter": 0.3, "seed": 4},
    {"periodic": False, "jitter": 0.2, "seed": 5},
    {"periodic": True, "packing": "hexagonal"},
])
def test_free_surface_and_disordered_sets_match_a_dense_eigensolve(write_case, comm, particles):
    case, res = run(write_case, lattice_case(2, 12, **particles), comm)
    dense = np.linalg.eigvalsh(brute_force_case(case))
    assert res.n_components == 1
    assert res.lambda_min == pytest.approx(dense[1], rel=1e-8)
    assert res.lambda_max == pytest.approx(dense[-1], rel=1e-8)
    np.testing.assert_allclose(res.eigenvalues, dense, rtol=0, atol=1e-9 * dense[-1])


def test_one_and_two_ranks_agree(write_case, comm):
    """Under mpiexec -n 2 this compares a COMM_SELF run with the COMM_WORLD run, and each with a
    dense eigensolve of the brute-force matrix (its non-zeros too): within the error estimates."""
    data = lattice_case(2, 20, jitter=0.2, seed=9)
    data["solve"] = {"spectrum": "none", "tol": 1e-11}
    case, serial = run(write_case, data, MPI.COMM_SELF)
    _, parallel = run(write_case, data, comm)
    a = brute_force_case(case)
    dense = np.linalg.eigvalsh(a)
    assert serial.mpi_size == 1 and parallel.mpi_size == comm.size
    for res in (serial, parallel):
        for name, exact in (("lambda_min", dense[1]), ("lambda_max", dense[-1])):
            s = res.solves[name]
            assert s["relative_error_estimate"] <= 1e-11
            assert abs(getattr(res, name) / exact - 1) <= max(s["relative_error_estimate"], 1e-15), name
        assert abs(res.condition_number / (dense[-1] / dense[1]) - 1) <= max(res.condition_number_error_estimate, 1e-15)
        assert res.nnz == np.count_nonzero(a)
    assert parallel.condition_number == pytest.approx(serial.condition_number, rel=1e-10)
    if comm.rank == 0:
        np.testing.assert_array_equal(parallel.positions, serial.positions)
        np.testing.assert_array_equal(parallel.positions, case.particles.positions(np.arange(400)))


def test_pinned_pressure_is_the_reduced_matrix(write_case, comm):
    data = lattice_case(2, 10)
    data["solve"]["constant_mode"] = "pin"
    case, res = run(write_case, data, comm)
    reduced = np.linalg.eigvalsh(brute_force_case(case)[1:, 1:])
    assert res.operator == "pinned" and len(res.eigenvalues) == 99
    assert res.lambda_min == pytest.approx(reduced[0], rel=1e-8)
    assert res.lambda_max == pytest.approx(reduced[-1], rel=1e-8)
    exact = theory.exact_spectrum(make_kernel("wendland-c2", 2, 2.0), case.particles)
    assert reduced[0] < exact[1]  # pinning one particle lowers λ_min (interlacing)
    assert res.theory is None  # the lattice theory is for the deflated operator


def test_extra_components_are_deflated_not_returned_as_zero(write_case, comm, tmp_path):
    meshio = pytest.importorskip("meshio")
    rng = np.random.default_rng(0)
    blob = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0)), -1).reshape(-1, 2)
    pts = np.concatenate([blob, blob + [20.0, 0.0], blob + [0.0, 30.0]]) + 0.05 * rng.random((75, 2))
    path = tmp_path / "three-blobs.vtu"
    meshio.write_points_cells(str(path), np.c_[pts, np.zeros(75)], [("vertex", np.arange(75)[:, None])])
    data = {"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0},
            "kernel": {"h_over_dr": 1.5}, "solve": {"spectrum": "full"}, "output": {"plots": False}}
    case, res = run(write_case, data, comm)
    dense = np.linalg.eigvalsh(brute_force_case(case))
    assert res.n_components == 3
    assert np.all(np.abs(dense[:3]) < 1e-12) and dense[3] > 1e-3
    assert res.lambda_min == pytest.approx(dense[3], rel=1e-8)
    assert res.lambda_max == pytest.approx(dense[-1], rel=1e-8)


def test_spectral_density_follows_the_full_spectrum(write_case, comm):
    data = lattice_case(2, 24, jitter=0.2, seed=2)
    data["solve"] = {"spectrum": "density", "density": {"moments": 120, "vectors": 30, "points": 300}}
    case, res = run(write_case, data, comm)
    x, rho = res.density["x"], res.density["density"]
    # The weight of the density is μ_0 = Σ_p z_pᵀ P z_p / (vectors N), P = I − 11ᵀ/N: the
    # constant projected out of each Rademacher probe z_p takes (Σ z_p)²/N from it.  The probes
    # are drawn here as the pipeline defines them (the signs of stream (seed, probe, block 0):
    # N < 4096, one block).  Without the projection μ_0 would be 1: the effect is 1 − μ_0 (2.8e-3
    # here); the stored μ_0 and the weight of the stored density by Gauss–Chebyshev quadrature on
    # its own nodes (exact for the series, of degree 119 < 2 · 300) agree with the probes' μ_0 to
    # rounding (N ε ~ 1e-13), far below that effect (the former check, 0.02, was 11× it).
    n, d = 576, res.density
    probes = [(np.random.default_rng([d["seed"], p, 0]).integers(0, 2, 4096) * 2.0 - 1.0)[:n]
              for p in range(d["n_vectors"])]
    mu0 = np.mean([n - z.sum() ** 2 / n for z in probes]) / n
    effect, tolerance = 1.0 - mu0, 1e-12
    assert effect > 1e6 * tolerance
    assert d["moments"][0] == pytest.approx(mu0, rel=tolerance)
    centre, half = 0.5 * (d["upper"] + d["lower"]), 0.5 * (d["upper"] - d["lower"])
    t = (x - centre) / half
    weight = np.sum(rho * np.sqrt(1.0 - t * t)) * np.pi / len(t) * half
    assert weight == pytest.approx(mu0, rel=tolerance)
    assert np.all(x >= 0) and x[-1] <= 1.01 * res.lambda_max
    # the cumulative distribution agrees with the exact counting function
    dense = np.linalg.eigvalsh(brute_force_case(case))[1:]
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(x))])
    counting = np.searchsorted(dense, x) / 576
    assert np.max(np.abs(cdf - counting)) < 0.06


def test_command_line_options_override_the_case_per_solve(write_case, comm):
    data = lattice_case(2, 12)
    data["solve"] = {"tol": 1e-9, "lambda_min_method": "krylovschur", "lambda_max_method": "krylovschur"}
    _, res = run(write_case, data, comm, petsc_options={"eps_tol": "1e-7", "lambda_max_eps_tol": "1e-6",
                                                         "lambda_min_eps_ncv": "20"})
    assert res.solves["lambda_min"]["residual_tol"] == 1e-7  # plain option: every solve
    assert res.solves["lambda_max"]["residual_tol"] == 1e-6  # prefixed option wins for its solve
    assert res.solves["lambda_min"]["ncv"] == 20
    assert res.solves["lambda_min"]["tol"] == 1e-9  # the error asked for, kept beside it


def test_an_eps_type_on_the_command_line_hands_an_end_to_slepc(write_case, comm):
    data = lattice_case(2, 12)
    data["solve"] = {"lambda_min_method": "lanczos"}
    _, res = run(write_case, data, comm, petsc_options={"lambda_max_eps_type": "krylovschur"})
    assert res.solves["lambda_max"]["method"].startswith("krylovschur")
    assert res.solves["lambda_min"]["method"] == "lanczos"  # the other end is left as the case asks
    exact = theory.exact_spectrum(make_kernel("wendland-c2", 2, 2.0), load_case(write_case(data)).particles)
    assert res.lambda_max == pytest.approx(exact[-1], rel=1e-10)
    from petsc4py import PETSc

    assert not PETSc.Options().hasName("lambda_max_eps_tol")  # the database is left clean


def test_non_convergence_is_an_error_naming_the_reason(write_case, comm):
    data = lattice_case(2, 30)
    data["solve"] = {"tol": 1e-14, "lambda_min_method": "krylovschur"}
    with pytest.raises(NotConvergedError, match="DIVERGED_ITS"):
        run(write_case, data, comm, petsc_options={"eps_max_it": "1"})
    data["solve"] = {"tol": 1e-12, "max_steps": 30}
    with pytest.raises(NotConvergedError, match="max_steps = 30"):
        run(write_case, data, comm)


def test_theory_modes_are_stored_beside_the_full_spectrum(write_case, comm):
    case, res = run(write_case, lattice_case(2, 10), comm)
    K, approx = res.theory_modes["wave_numbers"], res.theory_modes["eigenvalues_eq29"]
    assert len(K) == 100 and K[0] == 0.0
    # the lowest non-zero mode is k = (1, 0): |K| = 2π/(n δr), and (29) overestimates it (paper §4.1)
    assert K[1] == pytest.approx(2 * np.pi / 10, rel=1e-14)
    assert approx[1] == pytest.approx(res.theory["lambda_min_eq30"], rel=1e-12)
    assert np.all(approx[1:] >= res.eigenvalues_exact[1:] * (1 - 1e-12))


def test_a_full_spectrum_alone_gives_the_extremes(write_case, comm):
    data = lattice_case(2, 12, jitter=0.1)
    data["solve"] = {"extremes": False, "spectrum": "full"}
    case, res = run(write_case, data, comm)
    dense = np.linalg.eigvalsh(brute_force_case(case))
    assert res.solves == {}
    assert res.lambda_min == pytest.approx(dense[1], rel=1e-10)
    assert res.condition_number == pytest.approx(dense[-1] / dense[1], rel=1e-10)
    # LAPACK's bound on every eigenvalue, 256 ε ‖A‖₂, relative to each end (docs/solvers.md §2)
    bound = 256 * np.finfo(float).eps * dense[-1]
    assert res.condition_number_error_estimate == pytest.approx(bound / dense[1] + bound / dense[-1], rel=1e-8)
    assert abs(res.condition_number / (dense[-1] / dense[1]) - 1) <= res.condition_number_error_estimate


@pytest.mark.parametrize("particles", [{}, {"periodic": False, "jitter": 0.3, "seed": 8}])
def test_preconditioned_davidson_gives_the_same_lambda_min(write_case, comm, particles):
    data = lattice_case(2, 16, **particles)
    data["solve"]["lambda_min_method"] = "gd-gamg"
    case, res = run(write_case, data, comm)
    dense = np.linalg.eigvalsh(brute_force_case(case))
    s = res.solves["lambda_min"]
    assert s["method"] == "gd/precond/gamg"
    assert res.lambda_min == pytest.approx(dense[1], rel=s["tol"])
    assert s["relative_error_estimate"] <= s["tol"] == 1e-10
    assert abs(res.lambda_min / dense[1] - 1) <= max(s["relative_error_estimate"], 1e-14)


@pytest.mark.parametrize("method", ["gd-hypre", "davidson-hypre"])
def test_davidson_stops_once_the_cluster_estimate_meets_tol(write_case, comm, monkeypatch, method):
    """The λ_min Davidson solve stops as soon as the cluster's Temple estimate from the residuals
    (SLEPc's estimates, or the project's Davidson's own) is below half of tol (``ESTIMATE_MARGIN``),
    before the last value, only the gap, reaches ``LOOSE_LAST``: fewer iterations (gd-hypre,
    measured 28 against 30 at 80², 33 against 37 at 500²), the same value within both estimates,
    certified in one attempt (the estimate's honesty against dense eigensolves: test_hypre.py)."""
    from sph_slepc.solve.petsc import eigen

    data = lattice_case(2, 80, jitter=0.2, seed=4)
    data["solve"] = {"tol": 1e-6, "lambda_min_method": method}
    _, res = run(write_case, data, comm)
    monkeypatch.setattr(eigen, "ESTIMATE_MARGIN", 0.0)  # the loose last value's rule alone (both solvers)
    _, loose = run(write_case, data, comm)
    s, t = res.solves["lambda_min"], loose.solves["lambda_min"]
    assert s["attempts"] == t["attempts"] == 1
    assert s["iterations"] < t["iterations"]
    assert s["relative_error_estimate"] <= 1e-6
    assert abs(res.lambda_min / loose.lambda_min - 1) <= s["relative_error_estimate"] + t["relative_error_estimate"]


def test_auto_method_follows_the_estimated_condition_number(write_case):
    from sph_slepc.solve.methods import lambda_min_method

    def method(dim, n, **particles):
        case = load_case(write_case({"particles": {"kind": "lattice", "dim": dim, "n": n, **particles}}))
        return lambda_min_method(case, make_kernel("wendland-c2", dim, 2.0))[0]

    # Eq. (36): κ ≈ 1.944 (L / 6.62)²: 160 at L = 60, 442 at L = 100, 3 980 at L = 300
    assert method(2, 60) == "krylovschur"
    assert method(2, 100) == "davidson-hypre"
    assert method(2, 300) == "davidson-hypre"
    assert method(3, 20) == "krylovschur"  # κ ≈ 18
    assert method(3, 30) == "davidson-hypre"  # κ ≈ 40: in 3-D the products cost more, the crossover is lower
    assert method(2, 300, periodic=False) == "davidson-hypre"


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_lambda_max_residual_tolerance_follows_the_gap(write_case, comm, tol):
    """At the top of a jittered set the gap is a small fraction of λ_max, so the first residual
    tolerance sqrt(tol/(2 nev)) cannot certify tol; the solve lowers it as the gap shows and
    certifies in one attempt, the error within the estimate (against a dense eigensolve)."""
    data = lattice_case(2, 30, jitter=0.2, seed=3)
    data["solve"] = {"tol": tol, "lambda_max_method": "krylovschur"}  # auto: Lanczos on this set
    case, res = run(write_case, data, comm)
    exact = np.linalg.eigvalsh(brute_force_case(case))[-1]
    s = res.solves["lambda_max"]
    assert s["method"] == "krylovschur/shift" and s["attempts"] == 1
    assert s["residual_tol"] < np.sqrt(tol / (2 * 3))
    assert s["relative_error_estimate"] <= tol
    assert abs(res.lambda_max / exact - 1) <= max(s["relative_error_estimate"], 1e-15)


@pytest.mark.parametrize("dim,n,jitter,periodic,tol", [(2, 30, 0.2, True, 1e-6), (2, 24, 0.45, True, 1e-10),
                                                      (3, 9, 0.2, True, 1e-8), (2, 24, 0.2, False, 1e-8)])
def test_lambda_max_of_a_strongly_jittered_lattice_by_lanczos(write_case, comm, dim, n, jitter, periodic, tol):
    """``auto`` takes the Lanczos run for λ_max from jitter 0.1 δr on (random displacements
    split the top into simple values far apart), and its error is within its estimate and tol
    against a dense eigensolve."""
    data = lattice_case(dim, n, jitter=jitter, seed=5, periodic=periodic)
    data["solve"] = {"tol": tol}
    case, res = run(write_case, data, comm)
    exact = np.linalg.eigvalsh(brute_force_case(case))[-1]
    s = res.solves["lambda_max"]
    assert s["method"] == "lanczos"
    assert s["relative_error_estimate"] <= tol
    assert abs(res.lambda_max / exact - 1) <= max(s["relative_error_estimate"], 1e-15)


@pytest.mark.parametrize("time,tol", [(0.3, 1e-10), (1.0, 1e-6), (2.0, 1e-8)])
def test_lambda_max_of_a_taylor_green_snapshot_is_certified_by_its_residual(write_case, comm, time, tol):
    """The top of a Taylor–Green snapshot is a plateau of near-degenerate values (relative
    spacings 1e-9 to 1e-7 at 20²) that a Krylov solve does not resolve in time: with the
    nearest-gap estimate Krylov–Schur said 1.8e-13 of an error of 1.3e-7 (t = 1, tol 1e-6) and
    missed tol at t = 0.3, tol 1e-10 (6.7e-10).  On a set that is not a lattice λ_max is
    certified by its residual alone; the error is within that estimate and tol (dense eigensolve)."""
    data = {"particles": {"kind": "taylor-green", "n": 20, "time": time},
            "kernel": {"name": "wendland-c2", "h_over_dr": 2.0}, "solve": {"tol": tol}, "output": {"plots": False}}
    case, res = run(write_case, data, comm)
    exact = np.linalg.eigvalsh(brute_force_case(case))[-1]
    s = res.solves["lambda_max"]
    assert s["method"] == "krylovschur/shift"
    assert s["relative_error_estimate"] <= tol
    assert s["relative_error_estimate"] >= s["relative_residual"] * (1 - 1e-12)  # the residual itself
    assert abs(res.lambda_max / exact - 1) <= max(s["relative_error_estimate"], 1e-15)


@pytest.mark.parametrize("dim,n,packing,surface,tol", [(2, 24, "cubic", "neumann", 1e-8), (2, 17, "cubic", "dirichlet", 1e-10),
                                                      (3, 8, "cubic", "dirichlet", 1e-6), (3, 6, "bcc", "neumann", 1e-8)])
def test_lambda_max_of_a_free_surface_lattice_by_lanczos(write_case, comm, dim, n, packing, surface, tol):
    """On a perfect free-surface lattice whose box has the lattice's symmetry ``auto`` takes the
    Lanczos run for λ_max (the plateau at its top costs Krylov–Schur thousands of restarts), and
    its error is within its estimate (dense eigensolve of the operator, Dirichlet rows removed)."""
    data = lattice_case(dim, n, periodic=False, packing=packing, free_surface=surface)
    data["solve"] = {"tol": tol}
    case, res = run(write_case, data, comm)
    a, _ = brute_force_operator(case)
    s = res.solves["lambda_max"]
    assert s["method"] == "lanczos"
    assert s["relative_error_estimate"] <= tol
    assert abs(res.lambda_max / np.linalg.eigvalsh(a)[-1] - 1) <= max(s["relative_error_estimate"], 1e-15)


@pytest.mark.parametrize("dim,n,kernel,particles", [
    (2, 24, "cubic-spline", {"periodic": False}),  # Lanczos was 11.5 times its estimate here
    (2, 18, "cubic-spline", {"periodic": False, "walls": {"model": "mirror", "sides": ["x-", "x+", "y-"]}}),  # 13.6
    (3, 12, "quintic-spline", {"periodic": False}),  # 50 times
    (2, 24, "quintic-spline", {}),  # periodic: 1.9 times, and Krylov–Schur needed 176 restarts
])
def test_lambda_max_of_a_perfect_lattice_with_a_spline_kernel(write_case, comm, dim, n, kernel, particles):
    """The splines' F2 peaks inside the zone: the top of a perfect lattice's spectrum is a cluster
    of near-equal values, where the unrestarted Lanczos run's estimate was not honest; ``auto``
    takes Krylov–Schur there, and its error is within its estimate (dense eigensolve, tol 1e-6)."""
    data = lattice_case(dim, n, 2.0, kernel, **particles)
    data["solve"] = {"tol": 1e-6}
    case, res = run(write_case, data, comm)
    a, _ = brute_force_operator(case)
    s = res.solves["lambda_max"]
    assert s["method"] == "krylovschur/shift" and s["relative_error_estimate"] <= 1e-6
    assert abs(res.lambda_max / np.linalg.eigvalsh(a)[-1] - 1) <= max(s["relative_error_estimate"], 1e-15)


def test_auto_lambda_max_method_follows_the_jitter(write_case):
    from sph_slepc.particles.lattice import STRONG_JITTER
    from sph_slepc.solve.methods import lambda_max_method

    def method(**particles):
        case = load_case(write_case({"particles": {"kind": "lattice", "dim": 2, "n": 20} | particles}))
        return lambda_max_method(case)[0]

    assert method() == "lanczos"  # a perfect periodic lattice: the plateau
    assert method(jitter=STRONG_JITTER) == method(jitter=0.3, periodic=False) == "lanczos"
    assert method(jitter=0.05) == method(jitter=0.05, periodic=False) == "krylovschur"  # near-degenerate clusters
    assert method(jitter=0.3, **{"packing": "hexagonal"}) == "lanczos"
    # a perfect free-surface lattice: Lanczos in a box of its own symmetry, not for the hexagonal
    # lattice's near-degenerate top pair nor a line's two ends
    assert method(periodic=False) == method(periodic=False, dim=3, packing="fcc") == "lanczos"
    assert method(periodic=False, packing="hexagonal") == method(periodic=False, dim=1) == "krylovschur"


@pytest.mark.parametrize("n,surface,tol", [(16, "dirichlet", 1e-4), (24, "neumann", 1e-5)])
def test_residual_tolerance_stops_where_the_residual_alone_certifies(write_case, comm, n, surface, tol):
    """The top two values of a free-surface hexagonal lattice are a near-degenerate pair (1.1e-6
    and 6.5e-6 apart, relative, at n = 16 and 24), so sqrt(tol · gap/|θ|) falls below tol; there
    ‖r‖ ≤ tol |θ| alone certifies the error, and the tolerance is not lowered past it (against a
    dense eigensolve).  Whether the pair is resolved before the solve stops depends on the start
    vector, and so on the ranks: when it is not, ‖r‖²/gap takes the gap past the pair and may
    understate the error, which stays below the pair's split (and tol)."""
    data = lattice_case(2, n, packing="hexagonal", periodic=False, free_surface=surface)
    data["solve"] = {"tol": tol}
    case, res = run(write_case, data, comm)
    top = np.linalg.eigvalsh(brute_force_operator(case)[0])[::-1]
    s = res.solves["lambda_max"]
    assert s["method"] == "krylovschur/shift" and s["attempts"] == 1
    assert s["residual_tol"] >= tol * (1 - 1e-12)
    assert s["relative_error_estimate"] <= tol
    error = abs(res.lambda_max / top[0] - 1)
    assert error <= tol
    assert error <= max(s["relative_error_estimate"], (top[0] - top[1]) / top[0], 1e-15)


@pytest.mark.parametrize("method", ["gd-hypre", "davidson-hypre"])
@pytest.mark.parametrize("eps_type", ["gd", "jd", "lobpcg"])
def test_every_preconditioned_solver_of_the_command_line_certifies_lambda_min(write_case, comm, eps_type, method):
    """``-lambda_min_eps_type`` gd, jd or lobpcg on the gd-hypre solve (its basis sized for the
    solver: LOBPCG keeps three blocks of nev), or on davidson-hypre's (which it hands to SLEPc with
    the same preconditioner), against a dense eigensolve."""
    data = lattice_case(2, 30, jitter=0.2, seed=11)
    data["solve"] = {"tol": 1e-6, "lambda_min_method": method}
    case, res = run(write_case, data, comm, petsc_options={"lambda_min_eps_type": eps_type})
    exact = np.linalg.eigvalsh(brute_force_case(case))[1]
    s = res.solves["lambda_min"]
    assert s["method"] == f"{eps_type}/precond/hypre"
    assert s["relative_error_estimate"] <= 1e-6
    assert abs(res.lambda_min / exact - 1) <= max(s["relative_error_estimate"], 1e-12)


TRUNCATED = [
    (2, 30, {"jitter": 0.2, "seed": 11}, "gd-hypre", "deflate"),
    (2, 24, {"jitter": 0.2, "seed": 4}, "gd-gamg", "deflate"),
    (2, 24, {"periodic": False, "free_surface": "dirichlet"}, "gd-hypre", "deflate"),
    (2, 20, {"jitter": 0.1, "seed": 2}, "gd-hypre", "pin"),
    (3, 9, {"jitter": 0.2, "seed": 5}, "gd-hypre", "deflate"),
    (2, 30, {"jitter": 0.2, "seed": 11}, "davidson-hypre", "deflate"),
    (2, 24, {"jitter": 0.2, "seed": 4}, "davidson-gamg", "deflate"),
    (2, 24, {"periodic": False, "free_surface": "dirichlet"}, "davidson-hypre", "deflate"),
    (2, 20, {"jitter": 0.1, "seed": 2}, "davidson-hypre", "pin"),
    (3, 9, {"jitter": 0.2, "seed": 5}, "davidson-hypre", "deflate"),
]
STORED_METHOD = {"gd-hypre": "gd/precond/hypre", "gd-gamg": "gd/precond/gamg",
                 "davidson-hypre": "davidson/hypre", "davidson-gamg": "davidson/gamg"}


@pytest.mark.parametrize("dim,n,particles,method,constant_mode", TRUNCATED)
def test_the_multigrid_built_from_the_truncated_matrix_certifies_lambda_min(write_case, comm, dim, n, particles,
                                                                          method, constant_mode):
    """The Davidson methods build their multigrid from P_ρ (the pairs within ρ, 0.7 of -L's
    long-wave moment): a sparser matrix, while the eigenvalue is still that of -L (or of its
    Dirichlet or pinned reduction), against a dense eigensolve."""
    data = lattice_case(dim, n, **particles)
    data["solve"] = {"tol": 1e-8, "lambda_min_method": method, "constant_mode": constant_mode}
    case, res = run(write_case, data, comm)
    a, surface = brute_force_operator(case)
    if constant_mode == "pin":
        a = a[1:, 1:]
    dense = np.linalg.eigvalsh(a)
    exact = dense[0] if surface is not None or constant_mode == "pin" else dense[1]
    s = res.solves["lambda_min"]
    kernel = make_kernel("wendland-c2", dim, 2.0)
    assert s["method"] == STORED_METHOD[method]
    assert s["pc_matrix_radius"] == pytest.approx(kernel.radius_keeping_moment(0.7), rel=1e-12)
    assert 0 < s["pc_matrix_nnz"] < 0.6 * res.nnz
    assert s["relative_error_estimate"] <= 1e-8
    assert abs(res.lambda_min / exact - 1) <= max(s["relative_error_estimate"], 1e-13)


@pytest.mark.parametrize("method", ["gd-hypre", "davidson-hypre"])
def test_the_multigrid_falls_back_to_the_operator_when_the_truncation_strips_a_particle(write_case, comm, method):
    """``lambda_min_pc_moment`` so small that ρ is below the nearest-neighbour distance: P_ρ
    would be zero, so the multigrid is built from -L itself (and ``1`` asks for that outright);
    the same λ_min all three ways."""
    values = {}
    for moment in (0.7, 0.01, 1.0):
        data = lattice_case(2, 24, jitter=0.2, seed=3)
        data["solve"] = {"tol": 1e-9, "lambda_min_method": method, "lambda_min_pc_moment": moment}
        case, res = run(write_case, data, comm)
        s = res.solves["lambda_min"]
        assert (s["pc_matrix_nnz"] > 0) == (moment == 0.7)
        assert np.isnan(s["pc_matrix_radius"]) == (moment != 0.7)
        values[moment] = res.lambda_min
    exact = np.linalg.eigvalsh(brute_force_case(case))[1]
    for value in values.values():
        assert value == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("method", ["gd-hypre", "davidson-hypre"])
def test_the_truncated_matrix_is_not_built_for_a_solver_without_its_preconditioner(write_case, comm, method):
    data = lattice_case(2, 24, jitter=0.2, seed=3)
    data["solve"] = {"tol": 1e-8, "lambda_min_method": method}
    case, res = run(write_case, data, comm, petsc_options={"lambda_min_eps_type": "krylovschur"})
    s = res.solves["lambda_min"]
    assert s["method"] == "krylovschur/shift" and s["pc_matrix_nnz"] == -1
    assert res.lambda_min == pytest.approx(np.linalg.eigvalsh(brute_force_case(case))[1], rel=1e-8)
