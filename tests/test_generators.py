"""Generated sets: the Taylor–Green advection (exact invariants, RK4 order, reproducibility) and
Fickian shifting (deterministic, relaxes the concentration); both the same whatever the number
of ranks, and the pipeline on them against a dense eigensolve."""
import hashlib
import math

import numpy as np
import pytest
from conftest import brute_force_case

from sph_slepc.config import CaseError, load_case
from sph_slepc.particles import Lattice, ShiftedParticles, TaylorGreenParticles, rk4


def stream_function(x, length):
    k = 2.0 * math.pi / length
    return np.sin(k * x[:, 0]) * np.sin(k * x[:, 1])


def all_positions(p):
    return p.positions(np.arange(p.n_particles))


def test_taylor_green_at_time_zero_is_the_lattice():
    p = TaylorGreenParticles(8, spacing=0.5, time=0.0)
    lattice = Lattice(2, 8, spacing=0.5)
    np.testing.assert_array_equal(all_positions(p), lattice.positions(p.source_index))
    assert sorted(p.source_index) == list(range(64))
    assert p.periodic and np.all(p.box == 4.0) and p.dim == 2 and p.volume == 0.25
    assert not p.is_perfect_periodic_lattice and p.uniform_volume == 0.25


def test_taylor_green_trajectories_keep_the_stream_function():
    """ψ = sin(kx) sin(ky) is constant along every trajectory of the steady field."""
    p = TaylorGreenParticles(21, spacing=1.0, time=0.7)
    x = all_positions(p)
    start = Lattice(2, 21).positions(p.source_index)
    np.testing.assert_allclose(stream_function(x, 21.0), stream_function(start, 21.0), rtol=0, atol=1e-10)
    moved = np.linalg.norm(x - start, axis=1)
    assert moved.max() > 2.0  # they did move, several δr
    assert np.all((x >= 0) & (x < 21.0))
    # no two particles meet, though the saddle points squeeze pairs together (0.012 δr here):
    # the flow keeps areas, not shapes
    d = x[:, None, :] - x[None, :, :]
    d -= np.round(d / 21.0) * 21.0
    r = np.sqrt((d * d).sum(-1)) + 1e9 * np.eye(len(x))
    assert r.min() > 1e-3


def test_taylor_green_integration_is_fourth_order_and_reversible():
    xi = Lattice(2, 9).positions(np.arange(81)) / 9.0
    exact = rk4(xi, 0.6, 800)
    errors = [np.abs(rk4(xi, 0.6, s) - exact).max() for s in (25, 50)]
    assert 12.0 < errors[0] / errors[1] < 20.0  # 2^4
    back = rk4(rk4(xi, 0.6, 400), -0.6, 400)
    np.testing.assert_allclose(back, xi, atol=1e-11)
    p = TaylorGreenParticles(9, time=0.6)
    assert p.n_steps == 600
    assert p.integration_error < 1e-9 * p.spacing
    assert TaylorGreenParticles(9, time=0.6, steps=25).integration_error == pytest.approx(
        errors[0] * 9.0, rel=0.3)  # the step-halving (Richardson) estimate is the real error
    assert "integration error" in p.summary


def test_decaying_taylor_green_is_the_inviscid_one_at_the_reparametrised_time():
    viscous = TaylorGreenParticles(10, time=0.8, reynolds=100.0)
    tau = viscous.inviscid_time
    assert tau == pytest.approx((1.0 - math.exp(-8 * math.pi**2 * 0.8 / 100.0)) / (8 * math.pi**2 / 100.0))
    assert tau < 0.8
    np.testing.assert_array_equal(all_positions(viscous), all_positions(TaylorGreenParticles(10, time=tau)))


@pytest.mark.parametrize("make", [
    lambda: TaylorGreenParticles(14, time=0.4),
    lambda: TaylorGreenParticles(14, time=1.5, spacing=0.7),
    lambda: ShiftedParticles(2, 14, jitter=0.4, iterations=5),
    lambda: ShiftedParticles(3, 7, iterations=3, seed=2),
], ids=["tg-0.4", "tg-1.5", "shifted-2d", "shifted-3d"])
def test_neighbour_candidates_contain_every_neighbour(make):
    p = make()
    x = all_positions(p)
    N = p.n_particles
    R = 2.6 * p.spacing
    for start, end in [(0, N // 5), (N // 5, N // 2), (N // 2, N), (N - 1, N)]:
        cand = p.neighbour_candidates(start, end, R)
        assert np.all(np.diff(cand) > 0)
        d = x[start:end, None, :] - x[None, :, :]
        d -= np.round(d / p.box) * p.box
        near = np.nonzero((np.sqrt((d * d).sum(-1)) < R).any(0))[0]
        assert set(near) <= set(cand) and set(range(start, end)) <= set(cand)


def test_shifting_is_deterministic_and_relaxes_the_concentration():
    start = ShiftedParticles(2, 16, jitter=0.3, seed=4, iterations=0)
    np.testing.assert_array_equal(all_positions(start),
                                  Lattice(2, 16, jitter=0.3, seed=4).positions(np.arange(256)))
    shifted = ShiftedParticles(2, 16, jitter=0.3, seed=4, iterations=40)
    again = ShiftedParticles(2, 16, jitter=0.3, seed=4, iterations=40)
    np.testing.assert_array_equal(all_positions(shifted), all_positions(again))
    assert shifted.concentration_spread < 0.2 * start.concentration_spread
    assert shifted.last_shift < 0.05

    def nearest(p):
        x = all_positions(p)
        d = x[:, None, :] - x[None, :, :]
        d -= np.round(d / p.box) * p.box
        return (np.sqrt((d * d).sum(-1)) + 1e9 * np.eye(len(x))).min()

    assert nearest(shifted) > nearest(start)
    assert shifted.max_displacement < 0.6  # near the lattice: slabs stay slabs
    assert "40 iterations" in shifted.summary
    assert shifted.volume == 1.0 and np.all(shifted.volumes([0, 5]) == 1.0)
    with pytest.raises(ValueError, match="needs n >"):
        ShiftedParticles(2, 5)


def test_case_files_of_the_generated_kinds(write_case):
    case = load_case(write_case({"particles": {"kind": "taylor-green", "n": 11, "time": 0.3, "reynolds": 50}}))
    p = case.particles
    assert isinstance(p, TaylorGreenParticles) and p.n_particles == 121 and p.reynolds == 50.0
    assert p.steps is None and p.spacing == 1.0
    with pytest.raises(CaseError, match="particles.dim: must be an integer in .2, 2."):
        load_case(write_case({"particles": {"kind": "taylor-green", "n": 11, "dim": 3}}))
    with pytest.raises(CaseError, match="particles.jitter: unknown key"):
        load_case(write_case({"particles": {"kind": "taylor-green", "n": 11, "jitter": 0.1}}))
    case = load_case(write_case({"particles": {"kind": "shifted", "dim": 2, "n": 12}}))
    p = case.particles
    assert isinstance(p, ShiftedParticles) and (p.iterations, p.jitter, p.coefficient) == (50, 0.25, 0.1)
    with pytest.raises(CaseError, match="particles.n: the shifting kernel's support"):
        load_case(write_case({"particles": {"kind": "shifted", "dim": 2, "n": 4}}))
    with pytest.raises(CaseError, match="particles.coefficient"):
        load_case(write_case({"particles": {"kind": "shifted", "dim": 2, "n": 12, "coefficient": 2}}))


@pytest.mark.parametrize("particles", [
    {"kind": "taylor-green", "n": 12, "time": 0.5},
    {"kind": "shifted", "dim": 2, "n": 11, "iterations": 10, "seed": 3},
], ids=["taylor-green", "shifted"])
def test_generated_sets_are_the_same_on_every_rank_and_in_the_pipeline(write_case, comm, particles):
    pytest.importorskip("petsc4py")
    from sph_slepc.pipeline import run_case

    case = load_case(write_case({"particles": particles, "solve": {"spectrum": "full"},
                                 "output": {"plots": False}}))
    digest = hashlib.sha256(all_positions(case.particles).tobytes()).hexdigest()
    assert len(set(comm.allgather(digest))) == 1
    res = run_case(case, comm, quiet=True)
    dense = np.linalg.eigvalsh(brute_force_case(case))
    assert res.lambda_min == pytest.approx(dense[1], rel=1e-9)
    assert res.lambda_max == pytest.approx(dense[-1], rel=1e-9)
    np.testing.assert_allclose(res.eigenvalues, dense, atol=1e-9 * dense[-1])
    if comm.rank == 0:
        np.testing.assert_array_equal(res.positions, all_positions(case.particles))
