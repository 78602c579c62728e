"""Whether a run can start here, before any heavy work: the plan's memory a rank
(``solve/plan.py``) against what each node has, and PETSc's integer indices.  The single run's
refusal (``cli``) and each snapshot's of a series (``studies/series.py``, with the previous
snapshot's carried state beside the plan) are this one check."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ...kernels import make_kernel
from ..methods import lambda_max_method, lambda_min_method
from ..plan import make_plan, memory_limit


def plan_of(case, ranks: int, petsc_options: dict | None = None):
    """(the plan of ``case`` on ``ranks`` ranks, its kernel, its methods {name: method})."""
    kernel = make_kernel(case.kernel.name, case.particles.dim, case.kernel.h_over_dr, case.particles.spacing)
    methods = {"lambda_min": lambda_min_method(case, kernel)[0], "lambda_max": lambda_max_method(case)[0]}
    return make_plan(case, kernel, ranks, methods, petsc_options), kernel, methods


def ranks_on_node(comm) -> tuple[int, int]:
    """(ranks of ``comm`` on this rank's node, this rank's place among them)."""
    node = comm.Split_type(MPI.COMM_TYPE_SHARED)
    here, node_rank = node.size, node.rank
    node.Free()
    return here, node_rank


def node_fit(plan, comm, extra_per_rank: float = 0.0) -> tuple[int, int, float | None, bool]:
    """(ranks of ``comm`` on this rank's node, this rank's place among them, the node's
    ``memory_limit()`` or None, whether ``plan.memory_per_rank`` + ``extra_per_rank`` bytes for each
    of those ranks fits it) (collective)."""
    here, node_rank = ranks_on_node(comm)
    limit = memory_limit()
    return here, node_rank, limit, limit is None or (plan.memory_per_rank + extra_per_rank) * here <= limit


def refusal(plan, comm, extra_per_rank: float = 0.0) -> str | None:
    """Why ``plan`` cannot run on ``comm`` here (the same line on every rank, starting at the case's
    key ``particles``), or None: N or a rank's non-zeros past PETSc's largest index, then the
    memory of the ranks that share a node, ``plan.memory_per_rank`` + ``extra_per_rank`` bytes each,
    against that node's ``memory_limit()`` (collective)."""
    indices = plan.index_problem(int(np.iinfo(PETSc.IntType).max))
    if indices:
        return f"particles: {indices} (--dry-run shows the plan)"
    here, node_rank, limit, fits = node_fit(plan, comm, extra_per_rank)
    a_rank = plan.memory_per_rank + extra_per_rank
    mine = None
    if node_rank == 0 and not fits:
        held = (f"{extra_per_rank / 2**30:.2f} GiB" if extra_per_rank >= 2**30
                else f"{extra_per_rank / 2**20:.2f} MiB")
        carried = f", of which {held} the previous snapshot's vectors" if extra_per_rank else ""
        mine = (f"particles: the run needs about {a_rank * here / 2**30:.1f} GiB ({a_rank / 2**30:.2f} GiB a rank"
                f"{carried} × {here} ranks on this machine, N = {plan.n_particles}) and {limit / 2**30:.1f} GiB "
                "is available; use fewer particles or more machines (--dry-run shows the plan)")
    found = [line for line in comm.allgather(mine) if line]
    return found[0] if found else None


__all__ = ["node_fit", "plan_of", "ranks_on_node", "refusal"]
