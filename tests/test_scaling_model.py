"""The scaling model (``solve/scaling_model.py``): its terms against numbers worked out by hand
from the formulas of its docstring and docs/cluster.md, and the directions a model of strong and
weak scaling must go (plain Python: the same on any number of ranks)."""
import math

import pytest

from sph_slepc.config import Case, KernelSpec, OutputSpec, SolveSpec
from sph_slepc.kernels import make_kernel
from sph_slepc.particles import Lattice
from sph_slepc.solve import scaling_model as sm
from sph_slepc.solve.methods import lambda_max_method, lambda_min_method

NET = sm.Network(alpha=1e-6, beta=1e9)


def _case(dim, n, jitter=0.2):
    particles = Lattice(dim, n, jitter=jitter)
    case = Case(path="<model>", text="", name="model", particles=particles, kernel=KernelSpec("wendland-c2", 2.0),
                solve=SolveSpec(tol=1e-6), theory="auto", output=OutputSpec(file="r.h5", plots=False))
    kernel = make_kernel("wendland-c2", dim, 2.0, particles.spacing)
    methods = {"lambda_min": lambda_min_method(case, kernel)[0], "lambda_max": lambda_max_method(case)[0]}
    return case, kernel, methods


def test_the_halo_of_a_slab_and_of_a_cube_by_hand():
    # 2-D N = 10⁶ (1000²) on 4 ranks, halo 3.5 spacings wide: slabs of 250 rows of 1000 particles
    ghosts, neighbours = sm.halo(1e6, 4, 2, 3.5, "slab")
    assert ghosts == pytest.approx(2 * 3.5 * 1000) and neighbours == 2
    # cubes of side 500: (500 + 7)² − 500², from at most 3 other ranks (8 around, 3 exist)
    ghosts, neighbours = sm.halo(1e6, 4, 2, 3.5, "cube")
    assert ghosts == pytest.approx(507**2 - 500**2) and neighbours == 3
    # 3-D N = 10⁹ on 4096 ranks: slabs 0.24 planes thick reach ceil(3.5/0.244) = 15 ranks a side
    ghosts, neighbours = sm.halo(1e9, 4096, 3, 3.5, "slab")
    assert ghosts == pytest.approx(7e6) and neighbours == 30
    ghosts, neighbours = sm.halo(1e9, 4096, 3, 3.5, "cube")  # cubes of side 62.5
    assert ghosts == pytest.approx(69.5**3 - 62.5**3) and neighbours == 26
    assert sm.halo(1e6, 1, 2, 3.5, "cube") == (0.0, 0)
    assert sm.halo(1e4, 2, 2, 3.5, "slab")[0] == pytest.approx(700)  # 2 w s with s = 100
    with pytest.raises(ValueError, match="slab or cube"):
        sm.halo(1e6, 4, 2, 3.5, "strip")


def test_levels_and_steps_by_hand():
    # rows / 4 a level in 2-D down to 50: ln(10⁶/50)/ln 4 = 7.14 → 8 coarsenings, 9 levels
    assert sm.levels(1e6, 2) == 9
    assert sm.levels(1e9, 3) == math.ceil(math.log(2e7) / math.log(8)) + 1 == 10
    assert sm.levels(10, 2) == 1
    assert sm.davidson_steps(1e6) == pytest.approx(26.0)
    assert sm.davidson_steps(1e8) == pytest.approx(26.0 * 100**0.09)  # 39.3


def test_a_prediction_against_its_formula_worked_by_hand():
    """2-D n = 1000 (N = 10⁶) jittered, 4 ranks, α = 1 µs, β = 1 GB/s: each stage from the
    docstring's formula with the plan's z and products, every term written out."""
    case, kernel, methods = _case(2, 1000)
    assert methods == {"lambda_min": "davidson-hypre", "lambda_max": "lanczos"}
    pred = sm.predict(case, kernel, 4, methods, NET)
    z = math.pi * 4.0**2 + 1.0  # |B_R| / δr² + the diagonal, R = 2h = 4 δr
    n = 250_000
    ghosts = 2 * 3.5 * 1000  # slab halo: w = R/δr − 0.5 = 3.5 spacings each side
    t_r = 1e-6 * 2  # ⌈log₂ 4⌉ rounds
    t_x = 2 * 1e-6 + 8 * ghosts / 1e9
    work = z * n / sm.MATVEC_RATE
    assert pred.ghosts == pytest.approx(ghosts) and pred.neighbours == 2
    # λ_max: 150 Lanczos products (the plan's for a jittered set), 2 reductions each
    assert pred.stages["lambda_max"] == pytest.approx(150 * (work + t_x + 2 * t_r))
    # λ_min: 26 steps of 5.5 products' work; 9 levels × 4 exchanges a step + 20 a level for the
    # set-up, each from 2 neighbours; 7 halo volumes a step; 7 reductions a step
    latency = (26 * 9 * 4 + 9 * 20) * 2 * 1e-6
    comm = latency + 26 * 7 * t_x + 26 * 7 * t_r
    assert pred.stages["lambda_min"] == pytest.approx(26 * 5.5 * work + comm)
    assert pred.communication["lambda_min"] == pytest.approx(comm)
    # assembly: z n (1 + ½ z_ρ / z) / 6e6, no message; z_ρ the pairs within ρ (0.7 of the moment)
    rho = kernel.radius_keeping_moment(0.7)
    z_rho = math.pi * rho**2 + 1.0
    assert pred.communication["assembly"] == 0.0
    assert pred.stages["assembly"] == pytest.approx(z * n / 6e6 * (1 + 0.5 * z_rho / z))
    # output: 8 (d + 1) N bytes to rank 0 (3/4 of them cross the network) and written at 1 GB/s
    out = 24e6
    assert pred.stages["output"] == pytest.approx(t_r + out * 0.75 / 1e9 + out / 1e9)
    assert pred.memory_rank0 == pytest.approx(pred.memory_per_rank + out)
    assert pred.total == pytest.approx(sum(pred.stages.values()))


def test_oversubscribed_ranks_share_the_cores():
    case, kernel, methods = _case(2, 300)
    free = sm.predict(case, kernel, 8, methods, sm.Network(alpha=1e-6, beta=1e9))
    shared = sm.predict(case, kernel, 8, methods, sm.Network(alpha=1e-6, beta=1e9, cores=2))
    local = {k: free.stages[k] - free.communication[k] for k in free.stages}
    for stage in ("assembly", "lambda_min", "lambda_max"):
        assert shared.stages[stage] - shared.communication[stage] == pytest.approx(4 * local[stage])


def test_strong_scaling_is_faster_and_less_efficient_with_more_ranks():
    case, kernel, methods = _case(3, 464)  # N = 10⁸
    ranks = [1, 4, 16, 64, 256, 1024, 4096]
    preds = [sm.predict(case, kernel, p, methods) for p in ranks]
    totals = [p.total for p in preds]
    assert all(a > b for a, b in zip(totals, totals[1:])), totals
    eff = [sm.efficiency(preds[0], p) for p in preds]
    assert eff[0] == pytest.approx(1.0) and all(a >= b for a, b in zip(eff, eff[1:])) and eff[-1] < 1.0
    memory = [p.memory_per_rank for p in preds]
    assert all(a > b for a, b in zip(memory, memory[1:]))
    share = [sum(p.communication.values()) / p.total for p in preds]
    assert all(a <= b for a, b in zip(share, share[1:]))
    # a slower network costs more at every rank count past 1
    slow = [sm.predict(case, kernel, p, methods, sm.Network(alpha=2e-5, beta=1e9)).total for p in ranks]
    assert slow[0] == pytest.approx(totals[0]) and all(s > t for s, t in zip(slow[1:], totals[1:]))


def test_weak_scaling_takes_longer_as_n_and_p_grow():
    """N/P fixed at 2.4·10⁵ (3-D): more steps (N^0.09), more levels, longer reductions and a larger
    rank-0 output; the same local work a product."""
    totals = []
    for n, p in ((62, 1), (124, 8), (248, 64), (496, 512)):
        case, kernel, methods = _case(3, n)
        pred = sm.predict(case, kernel, p, methods, decomposition="cube")
        totals.append(pred.total)
        assert pred.n_particles / p == pytest.approx(62**3)
    assert all(a < b for a, b in zip(totals, totals[1:])), totals


def test_what_stops_the_scaling_is_named():
    case, kernel, methods = _case(3, 1000)  # N = 10⁹
    slabs = sm.predict(case, kernel, 4096, methods)
    assert any(why.startswith("halo:") for why in sm.limits(slabs))  # slabs thinner than the support
    cubes = sm.predict(case, kernel, 4096, methods, decomposition="cube")
    assert not any(why.startswith("halo:") for why in sm.limits(cubes))
    assert any(why.startswith("rank-0 output") for why in sm.limits(cubes))
    text = "\n".join(sm.lines(cubes, sm.predict(case, kernel, 1, methods), sm.INFINIBAND))
    for word in ("4096 rank(s)", "lambda_min", "whole run", "parallel efficiency", "GiB a rank", "limit"):
        assert word in text


@pytest.mark.parametrize("key, value", [("alpha", 0.0), ("beta", -1.0), ("core_speed", float("inf"))])
def test_a_network_of_nonsense_is_refused(key, value):
    with pytest.raises(ValueError, match=key):
        sm.Network(**{key: value})
