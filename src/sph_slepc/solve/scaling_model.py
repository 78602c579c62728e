"""What a run would cost on P ranks of a cluster: seconds per stage, the whole run, memory a rank
and parallel efficiency, from per-rank rates measured here and a network's latency α and
bandwidth β (plain Python, no PETSc; the derivation and the measurements: docs/cluster.md).

With ``n = N / P`` rows a rank, ``z`` non-zeros a row, ``s`` = ``max(1, P / cores)`` (ranks sharing
a core) and ``⌈log₂ P⌉`` rounds an allreduce:

* a reduction ``t_r = α ⌈log₂ P⌉``; a halo exchange ``t_x = m α + 8 g / β`` (``g`` ghost entries,
  from ``m`` neighbour ranks: ``halo``); a product ``t_p = s z n / MATVEC_RATE + t_x``;
* assembly: the plan's, ``s z n (1 + ½ share_ρ) / plan.ASSEMBLY_RATE`` (every rank makes its rows
  and halo by global index: no message), and for a particle file every rank reading it whole,
  ``P × bytes / fs_bandwidth``;
* components ``s z n / COMPONENTS_RATE + t_x + 2 (t_r + 16 m P / β)`` (two allgathers of links);
* matrix ``s z n / MATRIX_RATE + MATRIX_REDUCTIONS t_r``;
* λ_min by the project's Davidson: ``k = STEPS (N / 10⁶)^STEPS_GROWTH`` steps, each
  ``STEP_PRODUCTS`` products' work (V-cycle, product, orthogonalisation, the set-up shared out),
  ``VCYCLE_HALOS + 1`` halo volumes, ``LEVEL_EXCHANGES`` latencies on each of the ``L`` levels of
  the hierarchy (``levels``) and ``STEP_REDUCTIONS`` reductions; plus ``SETUP_EXCHANGES`` latencies
  a level for the set-up;
* λ_max (and λ_min by SLEPc or Lanczos): the plan's products, each ``t_p`` and
  ``REDUCTIONS_PER_PRODUCT[method]`` reductions;
* output: positions and volumes, ``8 (d + 1) N`` bytes, gathered on rank 0 (``t_r`` + bytes / β)
  and written there by one process (bytes / ``io_bandwidth``).

Memory a rank is the plan's (``solve.plan``), and rank 0 holds the gathered output besides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .plan import make_plan

#: Non-zeros a second of a product with its vector updates (Lanczos: λ_max seconds / products):
#: 2-D N = 10⁶ 80 products in 3.4 s on 2 ranks (5.7e8 a rank), 3-D N = 10⁶ 130 in 28.4 s (6.0e8).
MATVEC_RATE = 5.5e8
#: Components (local labels, SciPy) and the PETSc matrix on the rows' arrays, non-zeros a second.
COMPONENTS_RATE = 1.0e9
MATRIX_RATE = 4.0e9
MATRIX_REDUCTIONS = 16  # PETSc's log, matrix stage, 2–8 ranks
#: The project's Davidson (davidson-hypre on P_ρ): steps at N = 10⁶ and their growth N^γ (21 steps at
#: 2-D N = 9·10⁴, 26 at 10⁶; 3-D 26 at 2.16·10⁵, 23 at 10⁶: γ from the 2-D pair, 0.09), the work of
#: a step in products of -L (λ_min seconds / steps / product seconds, 1 rank: 2-D 5.4, 3-D 5.5), the
#: reductions a step (PETSc's log, λ_min stage / steps, 2–8 ranks).
STEPS = 26.0
STEPS_GROWTH = 0.09
STEP_PRODUCTS = 5.5
STEP_REDUCTIONS = 7.0
#: A V-cycle (1 down and 1 up sweep, residual, restriction, interpolation): halo exchanges a level
#: and its volume in fine-grid halos (operator complexity about 1.5 over ~4 exchanges); BoomerAMG's
#: set-up (HMIS, ext+i): exchanges a level; rows a level shrink by COARSENING[d]; stop at COARSE_ROWS.
LEVEL_EXCHANGES = 4
VCYCLE_HALOS = 6.0
SETUP_EXCHANGES = 20
COARSENING = {1: 2.0, 2: 4.0, 3: 8.0}
COARSE_ROWS = 50
#: Global reductions a product: the project's Lanczos 2 (α and β; measured 2 a product + 2), SLEPc's
#: Krylov–Schur 3 (classical Gram–Schmidt, its refinement and the norm).
REDUCTIONS_PER_PRODUCT = {"lanczos": 2.0}
OTHER_REDUCTIONS_PER_PRODUCT = 3.0
DAVIDSON_METHODS = ("davidson-hypre", "davidson-gamg", "gd-hypre", "gd-gamg")


@dataclass(frozen=True)
class Network:
    """A machine: latency ``alpha`` (s) and bandwidth ``beta`` (bytes/s) of a message, ``cores``
    (ranks past it share them: None, one a rank), the relative speed of a core (1: this project's
    machine), one process's write rate and the file system's aggregate read rate (bytes/s)."""

    alpha: float = 2.0e-6
    beta: float = 1.0e10
    cores: int | None = None
    core_speed: float = 1.0
    io_bandwidth: float = 1.0e9
    fs_bandwidth: float = 2.0e10

    def __post_init__(self):
        for name in ("alpha", "beta", "core_speed", "io_bandwidth", "fs_bandwidth"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"network {name} must be a positive number, not {value!r}")


#: A typical InfiniBand cluster: HDR100 (100 Gb/s), 2 µs MPI latency, about 10 GB/s a link.
INFINIBAND = Network()


@dataclass
class Prediction:
    n_particles: int
    ranks: int
    stages: dict = field(default_factory=dict)  # stage -> seconds
    communication: dict = field(default_factory=dict)  # stage -> seconds of it that are messages
    memory_per_rank: float = 0.0  # bytes (the plan's)
    memory_rank0: float = 0.0  # bytes, with the gathered output
    ghosts: float = 0.0  # ghost entries a rank
    neighbours: int = 0
    levels: int = 0
    reductions: float = 0.0  # global reductions of the run
    index_problem: str | None = None

    @property
    def total(self) -> float:
        return sum(self.stages.values())


def halo(N: float, P: int, dim: int, width: float, decomposition: str) -> tuple[float, int]:
    """(ghost entries, neighbour ranks) of a rank's block: ``slab`` (a lattice's contiguous global
    indices, a slab along axis 0: ``2 w s^(d-1)`` ghosts of side ``s = N^(1/d)``, whatever P) or
    ``cube`` (a compact block of side ``b = n^(1/d)``, as a Morton order gives: ``(b + 2w)^d − b^d``);
    ``w`` is the halo's width in spacings; at most ``N − n``."""
    if P <= 1:
        return 0.0, 0
    n = N / P
    if decomposition == "slab":
        side = N ** (1.0 / dim)
        thickness = side / P  # planes a rank
        ghosts = 2.0 * width * side ** (dim - 1)
        neighbours = 2 * math.ceil(width / thickness)
    elif decomposition == "cube":
        b = n ** (1.0 / dim)
        ghosts = (b + 2.0 * width) ** dim - n
        neighbours = (2 * math.ceil(width / b) + 1) ** dim - 1
    else:
        raise ValueError(f"decomposition: slab or cube, not {decomposition!r}")
    return min(ghosts, N - n), min(neighbours, P - 1)


def levels(N: float, dim: int) -> int:
    """Levels of the multigrid hierarchy: rows shrink by ``COARSENING[dim]`` a level down to
    ``COARSE_ROWS``."""
    return max(1, math.ceil(math.log(max(N / COARSE_ROWS, 1.0)) / math.log(COARSENING[dim])) + 1)


def davidson_steps(N: float) -> float:
    """Steps of the project's Davidson for λ_min: ``STEPS (N / 10⁶)^STEPS_GROWTH``."""
    return STEPS * (N / 1e6) ** STEPS_GROWTH


def predict(case, kernel, ranks: int, methods: dict, network: Network = INFINIBAND,
            petsc_options: dict | None = None, index_max: int = 2**31 - 1,
            decomposition: str | None = None) -> Prediction:
    """The model's seconds per stage, memory a rank and reductions of ``case`` on ``ranks`` ranks
    of ``network`` (the module docstring's formulas).  ``decomposition`` defaults to ``cube`` for
    particle files (Morton order) and ``slab`` otherwise."""
    plan = make_plan(case, kernel, ranks, methods, petsc_options)
    p = case.particles
    N, P, dim, z = float(plan.n_particles), int(ranks), p.dim, plan.nnz_per_row
    n = N / P
    is_file = "source_index" in dir(type(p))  # a particle file (read whole by every rank, in Morton order)
    decomposition = decomposition or ("cube" if is_file else "slab")
    width = max(plan.support_over_spacing - 0.5, 0.5)  # the outermost shell at r = R has no pair
    ghosts, m = halo(N, P, dim, width, decomposition)
    a, b = network.alpha, network.beta
    slow = max(1.0, P / network.cores if network.cores else 1.0) / network.core_speed
    t_r = a * math.ceil(math.log2(P)) if P > 1 else 0.0
    t_x = m * a + 8.0 * ghosts / b if P > 1 else 0.0
    work = slow * z * n / MATVEC_RATE  # one product's local work
    pred = Prediction(plan.n_particles, P, memory_per_rank=plan.memory_per_rank, ghosts=ghosts, neighbours=m,
                      index_problem=plan.index_problem(index_max))
    assembly = dict((stage, seconds) for stage, _, seconds in plan.stages)["assembly"]  # z n (1 + ½ share_ρ) / rate
    read = P * 8.0 * (dim + 1) * N / network.fs_bandwidth if is_file else 0.0
    _add(pred, "assembly", slow * assembly + read, read)
    gather_links = 2.0 * (t_r + 16.0 * m * P / b) if P > 1 else 0.0
    _add(pred, "components", slow * z * n / COMPONENTS_RATE + t_x + gather_links, t_x + gather_links)
    pred.reductions += 2 + MATRIX_REDUCTIONS
    _add(pred, "matrix", slow * z * n / MATRIX_RATE + MATRIX_REDUCTIONS * t_r, MATRIX_REDUCTIONS * t_r)
    for name in ("lambda_min", "lambda_max"):
        if name not in plan.products:
            continue
        method = methods[name]
        if name == "lambda_min" and method in DAVIDSON_METHODS:
            pred.levels = L = levels(N, dim)
            k = davidson_steps(N)
            latency = (k * L * LEVEL_EXCHANGES + L * SETUP_EXCHANGES) * m * a if P > 1 else 0.0
            comm = latency + k * (VCYCLE_HALOS + 1) * t_x + k * STEP_REDUCTIONS * t_r
            pred.reductions += k * STEP_REDUCTIONS
            _add(pred, name, k * STEP_PRODUCTS * work + comm, comm)
        else:
            products = plan.products[name]
            per = REDUCTIONS_PER_PRODUCT.get(method, OTHER_REDUCTIONS_PER_PRODUCT)
            comm = products * (t_x + per * t_r)
            pred.reductions += products * per
            _add(pred, name, products * work + comm, comm)
    out_bytes = 8.0 * (dim + 1) * N
    gather = t_r + out_bytes * (P - 1) / P / b
    _add(pred, "output", gather + out_bytes / network.io_bandwidth, gather + out_bytes / network.io_bandwidth)
    pred.memory_rank0 = plan.memory_per_rank + out_bytes
    return pred


def _add(pred: Prediction, stage: str, seconds: float, communication: float) -> None:
    pred.stages[stage] = seconds
    pred.communication[stage] = communication


def efficiency(one: Prediction, many: Prediction) -> float:
    """Parallel efficiency against 1 rank: ``T₁ / (P T_P)`` (strong scaling, the same N) or
    ``T₁ / T_P`` when the two runs have the same N/P (weak scaling)."""
    if one.n_particles == many.n_particles:
        return one.total / (many.ranks * many.total)
    return one.total / many.total


def limits(pred: Prediction) -> list[str]:
    """What stops this run from scaling further, largest first: the halo past the rank's own rows
    (surface over volume), the multigrid's coarse levels and the reductions (latency), rank-0
    output, a file read whole by every rank."""
    n = pred.n_particles / pred.ranks
    out = []
    if pred.ghosts > n:
        out.append(f"halo: {pred.ghosts:.3g} ghost entries a rank against {n:.3g} own rows")
    total = pred.total
    for stage, what in (("output", "rank-0 output"), ("lambda_min", "λ_min's messages (coarse levels, "
                        "reductions)"), ("lambda_max", "λ_max's messages (halo, reductions)"),
                        ("assembly", "every rank reading the whole file")):
        share = pred.communication.get(stage, 0.0) / total if total else 0.0
        if share >= 0.1:
            out.append(f"{what}: {share:.0%} of the run")
    return out


def lines(pred: Prediction, one: Prediction | None, network: Network) -> list[str]:
    """The prediction as ``--dry-run --ranks P`` prints it."""
    out = [f"model: {pred.ranks} rank(s) on a network of α = {network.alpha:.3g} s, β = {network.beta:.3g} B/s "
           f"(docs/cluster.md): {pred.ghosts:.3g} ghost entries a rank from {pred.neighbours} neighbour(s)"
           + (f", {pred.levels} multigrid levels" if pred.levels else "")]
    for stage, seconds in pred.stages.items():
        comm = pred.communication[stage]
        out.append(f"  {stage:<12} ~{_seconds(seconds):>9}  (messages {_seconds(comm)})")
    eff = f", parallel efficiency {efficiency(one, pred):.0%} against 1 rank" if one is not None and pred.ranks > 1 else ""
    out.append(f"  whole run    ~{_seconds(pred.total):>9}{eff}; {pred.reductions:.0f} global reductions")
    out.append(f"  memory       {pred.memory_per_rank / 2**30:.2f} GiB a rank, rank 0 "
               f"{pred.memory_rank0 / 2**30:.2f} GiB with the gathered output")
    for why in limits(pred):
        out.append(f"  limit        {why}")
    return out


def _seconds(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.3g} µs"
    if s < 1.0:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s" if s < 120 else f"{s / 60:.3g} min"
