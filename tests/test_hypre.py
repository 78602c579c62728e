"""λ_min by Davidson preconditioned with hypre BoomerAMG, the project's (``davidson-hypre``,
``petsc/davidson.py``) and SLEPc's (``gd-hypre``), against dense eigensolves of independently
assembled matrices: a jittered periodic set, a set of several connected components (every
indicator deflated), free surfaces (Neumann and Dirichlet), 3-D; the error estimate is honest,
the preconditioner is set up once for all the attempts, and 1 and 2 ranks agree to the tolerance."""
import numpy as np
import pytest
from conftest import brute_force_operator

from sph_slepc.config import load_case

petsc = pytest.importorskip("petsc4py")
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

from sph_slepc.pipeline import run_case  # noqa: E402


METHODS = {"davidson-hypre": "davidson/hypre", "gd-hypre": "gd/precond/hypre"}  # case name: stored name


def lattice(dim, n, tol, solve=None, method="davidson-hypre", **particles):
    return {"particles": {"kind": "lattice", "dim": dim, "n": n, **particles},
            "solve": {"tol": tol, "lambda_min_method": method, **(solve or {})}, "output": {"plots": False}}


def three_blobs(tmp_path, tol, method="davidson-hypre"):
    meshio = pytest.importorskip("meshio")
    rng = np.random.default_rng(0)
    blob = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0)), -1).reshape(-1, 2)
    pts = np.concatenate([blob, blob + [20.0, 0.0], blob + [0.0, 30.0]]) + 0.05 * rng.random((108, 2))
    path = tmp_path / "three-blobs.vtu"
    meshio.write_points_cells(str(path), np.c_[pts, np.zeros(len(pts))], [("vertex", np.arange(len(pts))[:, None])])
    return {"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0},
            "kernel": {"h_over_dr": 1.5}, "solve": {"tol": tol, "lambda_min_method": method},
            "output": {"plots": False}}


SETS = {
    "jittered periodic": lambda tmp, tol, m: lattice(2, 16, tol, method=m, jitter=0.3, seed=4),
    "three components": three_blobs,
    "neumann free surface": lambda tmp, tol, m: lattice(2, 14, tol, method=m, periodic=False, jitter=0.2, seed=5),
    "dirichlet free surface": lambda tmp, tol, m: lattice(2, 14, tol, method=m, periodic=False,
                                                          free_surface="dirichlet"),
    "3-D jittered periodic": lambda tmp, tol, m: lattice(3, 7, tol, method=m, jitter=0.2, seed=1),
}


_probes = 0


def pc_setups() -> int:
    """PCSetUp's count over every PETSc log stage (the run logs each of its stages and solves as one)."""
    global _probes
    _probes += 1  # a stage of a new name is registered last: its id counts the stages so far
    event, stages = PETSc.Log.Event("PCSetUp"), PETSc.Log.Stage(f"test_hypre probe {_probes}").id
    return sum(int(event.getPerfInfo(stage)["count"]) for stage in range(stages + 1))


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("tol", [1e-6, 1e-10])
@pytest.mark.parametrize("name", list(SETS))
def test_lambda_min_matches_a_dense_eigensolve(write_case, comm, tmp_path, name, tol, method):
    PETSc.Log.begin()
    case = load_case(write_case(SETS[name](tmp_path, tol, method)))
    before = pc_setups()
    res = run_case(case, comm, quiet=True)
    setups = pc_setups() - before
    a, surface = brute_force_operator(case)
    dense = np.linalg.eigvalsh(a)
    null = 0 if surface is not None else res.n_components
    assert np.all(np.abs(dense[:null]) < 1e-10 * dense[-1]) and dense[null] > 1e-8 * dense[-1]
    exact = dense[null]
    s = res.solves["lambda_min"]
    assert s["method"] == METHODS[method]
    assert s["deflation_dim"] == null
    # honest: the true error is within the estimate, and the estimate within tol
    assert s["relative_error_estimate"] <= tol
    assert abs(res.lambda_min / exact - 1) <= s["relative_error_estimate"]
    assert setups == 1  # one BoomerAMG set-up, whatever the number of attempts
    assert s["attempts"] >= 1
    if method == "davidson-hypre":  # counted over all attempts (``iterations``: the last one's), once a step
        assert s["pc_applications"] >= s["iterations"] >= 1
        if s["attempts"] == 1:
            assert s["pc_applications"] == s["iterations"]
        assert s["matvecs"] > s["pc_applications"]  # and each attempt's start and Rayleigh–Ritz


@pytest.mark.parametrize("method", list(METHODS))
def test_repeats_reuse_the_set_up(write_case, comm, method):
    """Two values of the split lowest shell, whose gap the first residual tolerance cannot
    certify: the repeats run on the hierarchy that the first attempt built."""
    PETSc.Log.begin()
    case = load_case(write_case(lattice(2, 40, 1e-8, solve={"lambda_min_nev": 2}, method=method, jitter=0.2, seed=0)))
    before = pc_setups()
    res = run_case(case, comm, quiet=True)
    assert res.solves["lambda_min"]["attempts"] >= 2
    assert pc_setups() - before == 1


@pytest.mark.parametrize("method", list(METHODS))
def test_the_whole_split_shell_certifies_in_one_attempt(write_case, comm, method):
    """With the 2d + 1 values of the default, the gap of the estimate is the one past the split
    shell: one attempt at the first residual tolerance, the same λ_min as the repeats of nev 2."""
    whole = run_case(load_case(write_case(lattice(2, 40, 1e-8, method=method, jitter=0.2, seed=0))), comm, quiet=True)
    pair = run_case(load_case(write_case(lattice(2, 40, 1e-8, solve={"lambda_min_nev": 2}, method=method,
                                                 jitter=0.2, seed=0))), comm, quiet=True)
    s = whole.solves["lambda_min"]
    assert s["attempts"] == 1 and s["n_converged"] >= 4
    assert s["relative_error_estimate"] <= 1e-8
    assert whole.lambda_min == pytest.approx(pair.lambda_min, rel=2e-8)
    # both against a dense eigensolve of the brute-force matrix, within their estimates
    exact = np.linalg.eigvalsh(brute_force_operator(load_case(write_case(lattice(2, 40, 1e-8, method=method,
                                                                                jitter=0.2, seed=0))))[0])[1]
    for res in (whole, pair):
        assert abs(res.lambda_min / exact - 1) <= res.solves["lambda_min"]["relative_error_estimate"]


@pytest.mark.parametrize("method", list(METHODS))
def test_one_and_two_ranks_agree(write_case, comm, method):
    """Under mpiexec -n 2 this compares a COMM_SELF run with the COMM_WORLD run (BoomerAMG's
    coarsening differs with the partition; the certified values agree to tol), and each with a
    dense eigensolve of the brute-force matrix: the error within its estimate, both rank counts."""
    case = load_case(write_case(lattice(2, 30, 1e-9, method=method, jitter=0.2, seed=9)))
    serial = run_case(case, MPI.COMM_SELF, quiet=True)
    parallel = run_case(case, comm, quiet=True)
    exact = np.linalg.eigvalsh(brute_force_operator(case)[0])[1]
    for res in (serial, parallel):
        s = res.solves["lambda_min"]
        assert s["method"] == METHODS[method] and s["relative_error_estimate"] <= 1e-9
        assert abs(res.lambda_min / exact - 1) <= s["relative_error_estimate"]
    assert parallel.lambda_min == pytest.approx(serial.lambda_min, rel=2e-9)


@pytest.mark.parametrize("method", ["davidson-hypre", "gd-hypre", "krylovschur"])
def test_the_estimate_bounds_the_error_on_a_split_shell(write_case, comm, method):
    """A jittered 2-D set of 10 000 particles at tol 1e-6 against the same set at 1e-12: the
    error is within the stored estimate, for the cluster's estimate (the Davidson methods, started
    from the box's lowest modes) and for the nearest-gap one (Krylov–Schur, one starting vector)."""
    def case(tol, chosen):
        data = lattice(2, 100, tol, jitter=0.2, seed=2)
        data["solve"]["lambda_min_method"] = chosen
        return load_case(write_case(data))

    reference = run_case(case(1e-12, "krylovschur"), comm, quiet=True).lambda_min
    res = run_case(case(1e-6, method), comm, quiet=True)
    s = res.solves["lambda_min"]
    assert s["relative_error_estimate"] <= 1e-6
    assert res.lambda_min >= reference * (1 - 1e-12)  # a Ritz value: from above
    assert res.lambda_min / reference - 1 <= s["relative_error_estimate"]
