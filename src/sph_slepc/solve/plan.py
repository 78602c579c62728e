"""The plan of a run before any heavy work: stages, methods, memory and time, from N, the
kernel's support and the number of ranks (plain Python, no PETSc).

Memory per rank (bytes), with ``z`` the non-zeros a row (the particles within the support of a
uniform set, ``|B_R| / V``, plus the diagonal) and ``n = N / ranks``:

* ``BASE`` for the interpreter, NumPy, SciPy, MPI and PETSc;
* the matrix, ``12 z n`` (4-byte column, 8-byte value), which the assembly writes once;
* the k-d tree of the rank's particles and halo, about ``TREE_BYTES`` a particle;
* for the Davidson methods (gd-*, davidson-*), P_ρ, the matrix their multigrid is built from
  (``12 z_ρ n``, z_ρ the pairs within ρ), held until λ_min is found;
* the largest of the transients that come after it: on a set that is not a lattice the copy of
  the strong links the nearly detached check makes (``21 z n``: 12 kept, a mask and a count);
  the eigensolver's basis (``2 ncv`` vectors
  of ``8 n``; about ``4 ncv`` for SLEPc's GD, with the products and work vectors, ``3 ncv`` for
  the project's Davidson), the multigrid hierarchy of those methods (``AMG_FACTOR[method]`` ×
  P_ρ; BoomerAMG's includes hypre's own copy of it), the dense spectrum on rank 0 (``16 N²``).

The coefficients were measured on this project's benchmarks (docs/performance.md, "Scale"); the estimate is
meant to be within a factor 1.5, to refuse runs that cannot fit instead of being killed.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from ..operator.laplacian import expected_pairs
from .methods import lambda_min_ncv
from .methods import preconditioner_radius

BASE = 130e6
TREE_BYTES = 120.0
#: Multigrid hierarchy over the matrix (BoomerAMG's with hypre's copy of the matrix; measured from the
#: peaks of 2-D N = 10⁶: 1.98 and 1.37 GB a rank with a 0.28 GB share; 3-D N = 216 000 needed less).
AMG_FACTOR = {"gd-gamg": 2.5, "gd-hypre": 2.2, "davidson-gamg": 2.5, "davidson-hypre": 2.2}
#: PC applications of a preconditioned Davidson λ_min solve, all its attempts, and a V-cycle in
#: products of its own matrix at ``MATVEC_RATE`` (measured, jittered, tol 1e-6: 2-D N = 90 000, 90
#: for gd-gamg and 46 for gd-hypre; 2-D N = 10⁶, a BoomerAMG V-cycle on -L 0.17 s, about 5
#: products; GAMG's 0.27 s, 5; on P_ρ about 5 of P_ρ's products: 2.2 of -L's in 2-D, 1.2 in 3-D).
#: The project's Davidson applies the preconditioner once a step: 21 and 27 applications for gd-hypre's
#: 46 and 56 (2-D N = 90 000 and 10⁶); GAMG's taken in the same proportion.
AMG_APPLIES = {"gd-gamg": (90, 5.0), "gd-hypre": (50, 5.0), "davidson-gamg": (50, 5.0), "davidson-hypre": (30, 5.0)}
#: Vectors of a preconditioned Davidson solve, in units of its ncv: SLEPc's GD about 4 (its basis,
#: their products and work space), the project's 3 (basis, products, the nev ≤ ncv/2 residuals).
BASIS_VECTORS = {"davidson-gamg": 3, "davidson-hypre": 3}
#: Assembly rate, non-zeros a second per rank, and matrix-vector product rate (measured here).
ASSEMBLY_RATE = 6e6
MATVEC_RATE = 4e8


@dataclass
class Plan:
    n_particles: int
    ranks: int
    nnz_per_row: float
    stages: list = field(default_factory=list)  # (stage, method or note, seconds)
    memory_per_rank: float = 0.0  # bytes, peak
    matrix_per_rank: float = 0.0
    products: dict = field(default_factory=dict)  # λ name -> matrix-vector products expected
    support_over_spacing: float = 0.0  # R / δr

    def index_problem(self, index_max: int) -> str | None:
        """Why PETSc's integers (largest value ``index_max``: 2³¹ − 1 for a default build) cannot
        hold this run, or None: the global size N, or a rank's non-zeros (the row pointers of its
        block of the AIJ matrix, about ``z N / ranks``), past the largest index."""
        if self.n_particles > index_max:
            return (f"N = {self.n_particles} passes PETSc's largest index {index_max}: it needs a PETSc "
                    "built with 64-bit indices (--with-64-bit-indices)")
        local = self.nnz_per_row * self.n_particles / self.ranks
        if local > index_max:
            ranks = math.ceil(1.1 * self.nnz_per_row * self.n_particles / index_max)
            return (f"about {local:.3g} non-zeros a rank on {self.ranks} rank(s) ({self.nnz_per_row:.0f} a row, "
                    f"N = {self.n_particles}) pass PETSc's largest index {index_max}: run on at least {ranks} "
                    "ranks, or with a PETSc built with 64-bit indices (--with-64-bit-indices)")
        return None

    def lines(self) -> list[str]:
        out = [f"plan: N = {self.n_particles} on {self.ranks} rank{'s' if self.ranks > 1 else ''}, "
               f"about {self.nnz_per_row:.0f} non-zeros a row, matrix {_size(self.matrix_per_rank)} a rank"]
        for stage, what, seconds in self.stages:
            out.append(f"  {stage:<12} {what:<52} ~{_seconds(seconds)}")
        out.append(f"  peak memory about {_size(self.memory_per_rank)} a rank, "
                   f"{_size(self.memory_per_rank * self.ranks)} for the {self.ranks} rank(s)")
        return out


def _size(b: float) -> str:
    return f"{b / 2**30:.2f} GiB" if b >= 2**30 else f"{b / 2**20:.0f} MiB"


def _seconds(s: float) -> str:
    return f"{s:.2g} s" if s < 120 else f"{s / 60:.2g} min"


def nnz_per_row(dim: int, support_radius: float, spacing: float) -> float:
    """Neighbours within the support of a set of number density 1/δr^d, plus the diagonal
    (``operator.laplacian.expected_pairs``, the assembly's own estimate)."""
    return expected_pairs(dim, support_radius, spacing**dim)


def make_plan(case, kernel, ranks: int, methods: dict, petsc_options: dict | None = None) -> Plan:
    """The plan of ``case`` on ``ranks`` ranks with the λ methods ``methods`` and the user's
    PETSc options ``petsc_options`` (they decide, as in the run, whether P_ρ is built)."""
    p = case.particles
    N = p.n_particles
    z = nnz_per_row(p.dim, kernel.support_radius, p.spacing)
    n = N / ranks
    matrix = 12.0 * z * n + 8.0 * n
    halo_layers = 2.0 * math.ceil(kernel.support_radius / p.spacing)
    side = max(N ** (1.0 / p.dim), 1.0)
    halo = min(N, n + halo_layers * N / side)
    tree = TREE_BYTES * halo
    transients = [16.0 * n]  # components: labels only
    detached = not p.is_lattice  # the nearly detached check copies the strong links
    if detached:
        transients.append(21.0 * z * n)
    plan = Plan(N, ranks, z, matrix_per_rank=matrix, support_over_spacing=kernel.support_radius / p.spacing)
    # P_ρ, the multigrid's matrix, as a share of the matrix (0 when it is not built)
    radius = preconditioner_radius(case, methods["lambda_min"], kernel, petsc_options)
    pc_share = 0.0 if radius is None else min(1.0, nnz_per_row(p.dim, radius, p.spacing) / z)
    # the same pass writes P_ρ's rows: measured 18-20 % more time for a share of 0.3-0.4
    plan.stages.append(("assembly", "bounded blocks into split AIJ arrays" + (", with P_ρ" if pc_share else ""),
                        z * n / ASSEMBLY_RATE * (1.0 + 0.5 * pc_share)))
    plan.stages.append(("components", "neighbour graph, one scatter" + (", and its strong links'" if detached else ""),
                        z * n / (10 * ASSEMBLY_RATE) * (2.0 if detached else 1.0)))
    matvec = z * n / MATVEC_RATE
    if case.solve.extremes:
        kappa = _kappa(case, kernel)
        for name in ("lambda_min", "lambda_max"):
            method = methods[name]
            ncv = (lambda_min_ncv(method, case.solve.lambda_min_ncv) if name == "lambda_min"
                   else case.solve.lambda_max_ncv)
            # the top of a perfect lattice is a plateau: Lanczos on a periodic one about 8 n
            # products, on a free-surface one about 4 n (3.9 n and 1.8 n at n = 300, 500:
            # Dirichlet, tol 1e-6), Krylov–Schur on a free-surface one about 1.6 n^1.6 (2-D, tol
            # 1e-6, measured: 5 500, 12 700 and 39 000 products at n = 150, 250, 500); disorder
            # makes it a peak that converges in a few restarts, or in 80-130 Lanczos products
            # (jittered 0.2, 2-D and 3-D, N = 216 000 to 10⁶)
            if p.is_perfect_periodic_lattice:
                top = 8.0 * side
            elif p.is_perfect_lattice:
                top = 4.0 * side if method == "lanczos" else 1.6 * side**1.6
            else:
                top = 150.0 if method == "lanczos" else 300.0
            if method == "lanczos":
                products = top if name == "lambda_max" else 40.0 * math.sqrt(kappa)
                transients.append(4 * 8.0 * n)
            elif method in AMG_FACTOR:
                applies, cycle = AMG_APPLIES[method]
                share = pc_share or 1.0
                products = applies * (1.0 + cycle * share)
                pc_matrix = pc_share * matrix
                # GD: P_ρ, the hierarchy over it, the basis, products and work vectors
                transients.append(pc_matrix + AMG_FACTOR[method] * share * matrix
                                  + BASIS_VECTORS.get(method, 4) * ncv * 8.0 * n)
            else:
                products = 10.0 * math.sqrt(kappa) if name == "lambda_min" else top
                transients.append(2 * ncv * 8.0 * n)
            plan.stages.append((name, f"{method}, about {products:.0f} products", products * matvec))
            plan.products[name] = products
    if case.solve.spectrum == "full":
        transients.append(16.0 * N * N)
        plan.stages.append(("spectrum", "dense LAPACK on rank 0", N**3 / 3e9))
    elif case.solve.spectrum == "density":
        d = case.solve.density
        plan.stages.append(("density", f"KPM, {d.moments} moments × {d.vectors} probes", d.moments * d.vectors * matvec))
    plan.memory_per_rank = BASE + matrix + tree + max(transients)
    return plan


def _kappa(case, kernel) -> float:
    from ..theory import condition_number_eq36

    spacing = case.particles.spacing
    longest = float(max(case.particles.extent))
    return condition_number_eq36(kernel, longest / spacing, spacing) if longest > 0 else 1.0


def available_memory() -> float | None:
    """MemAvailable of this machine (bytes), or None where /proc/meminfo does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        return None
    return None


def memory_limit() -> float | None:
    """The memory this run may use: ``SPH_SLEPC_MEMORY_LIMIT`` (bytes, for tests and shared
    machines) or the machine's available memory."""
    value = os.environ.get("SPH_SLEPC_MEMORY_LIMIT")
    if value:
        return float(value)
    return available_memory()
