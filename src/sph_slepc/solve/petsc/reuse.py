"""A previous snapshot's λ_min preconditioner applied to the next snapshot (a warm start of a
series, ``solve/warm.py``).

A preconditioner may be any SPD approximation of the operator: the hierarchy that BoomerAMG (or
GAMG) built from the previous snapshot's P_ρ still is one for the next snapshot, once it is applied
in the previous snapshot's row order.  With the permutation Π (row i of the new operator is the
previous particle Π(i), one to one), the reused preconditioner is K⁻¹ r = Πᵀ K_old⁻¹ Π r: a
scatter into the old rows' layout, the old V-cycle, the reverse scatter (a PETSc Python PC).
Every value and residual is still the new snapshot's matrix's; only the cost of a step changes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc

from ..warm import MAX_MEAN_DISPLACEMENT

#: Snapshots one hierarchy serves at most (the one it was built for and the reuses after it).
MAX_AGE = 8
#: A hierarchy is rebuilt once a λ_min solve it preconditioned took more Davidson steps than
#: this times the fewest any of its solves took (the particles have moved too far from it).
GROWTH = 1.3


@dataclass
class CarriedPreconditioner:
    """A set-up λ_min preconditioner (``ksp``, owned) and the global particle indices of the rows
    it was built for (``rows``, in its operator's order); ``age``: the snapshots since it was
    built; ``best_steps``: the fewest Davidson steps of the solves it preconditioned;
    ``last_steps``: those of the latest; ``ranks``: the size of its communicator."""

    ksp: PETSc.KSP
    rows: np.ndarray
    ranks: int
    age: int = 0
    best_steps: int = 0
    last_steps: int = 0
    pc_type: str = ""
    moved: float = 0.0  # the particles' mean displacement since it was built, in δr (summed a snapshot at a time)

    def rebuild_reason(self, ranks: int, moved: float = 0.0) -> str:
        """Why the next snapshot builds its own hierarchy instead ('' if it may reuse this one);
        ``moved``: the particles' mean displacement since the last snapshot, in δr."""
        if ranks != self.ranks:
            return f"built on {self.ranks} ranks, not {ranks}"
        if self.moved + moved > MAX_MEAN_DISPLACEMENT:
            return (f"the particles moved {self.moved + moved:.2g} δr on average since it was built (more than "
                    f"{MAX_MEAN_DISPLACEMENT:g} δr)")
        if self.age + 1 >= MAX_AGE:
            return f"{MAX_AGE} snapshots served"
        if self.last_steps > GROWTH * self.best_steps:
            return (f"λ_min took {self.last_steps} Davidson steps with it, more than {GROWTH:g} × the "
                    f"fewest ({self.best_steps})")
        return ""

    def destroy(self) -> None:
        self.ksp.destroy()


def permutation_to_previous(previous_rows: np.ndarray, n_previous: int, previous_of_rows: np.ndarray):
    """For each new operator row (in global row order), the previous operator row it maps to, given
    ``previous_of_rows`` (each new row's previous particle, ``warm.Mapping.index`` over all kept
    rows) and ``previous_rows`` (the previous operator rows' particles); None unless one to one."""
    if len(previous_of_rows) != len(previous_rows):
        return None
    row_of_particle = np.full(n_previous, -1, dtype=np.int64)
    row_of_particle[np.asarray(previous_rows, dtype=np.int64)] = np.arange(len(previous_rows))
    rows = row_of_particle[np.asarray(previous_of_rows, dtype=np.int64)]
    if np.any(rows < 0) or len(np.unique(rows)) != len(rows):
        return None
    return rows


class _Permuted:
    """The Python PC context applying Πᵀ K_old⁻¹ Π (``old``: a set-up PC; ``scatter``: from the new
    layout into the old one)."""

    def __init__(self, old: PETSc.PC, scatter: PETSc.Scatter, x_old: PETSc.Vec, y_old: PETSc.Vec):
        self.old, self.scatter, self.x_old, self.y_old = old, scatter, x_old, y_old
        self.name = old.getType()

    def apply(self, pc, x, y):
        self.scatter.scatter(x, self.x_old, PETSc.InsertMode.INSERT_VALUES, PETSc.ScatterMode.FORWARD)
        self.old.apply(self.x_old, self.y_old)
        self.scatter.scatter(self.y_old, y, PETSc.InsertMode.INSERT_VALUES, PETSc.ScatterMode.REVERSE)

    def destroy(self, pc=None):
        for obj in (self.scatter, self.x_old, self.y_old):
            obj.destroy()


def permuted_ksp(carried: CarriedPreconditioner, mat: PETSc.Mat, to_previous: np.ndarray) -> PETSc.KSP:
    """A KSP (``preonly``) whose PC applies ``carried``'s hierarchy to vectors of ``mat`` in the
    previous rows' order (``to_previous``: each global row of ``mat``, its previous row; one to one)."""
    old = carried.ksp.getPC()
    old.setReusePreconditioner(True)
    x_old = old.getOperators()[1].createVecRight()
    y_old = x_old.duplicate()
    template = mat.createVecRight()
    start, end = x_old.getOwnershipRange()
    new_of_old = np.empty(len(to_previous), dtype=PETSc.IntType)
    new_of_old[to_previous] = np.arange(len(to_previous), dtype=PETSc.IntType)
    is_from = PETSc.IS().createGeneral(new_of_old[start:end], comm=mat.getComm())
    is_to = PETSc.IS().createStride(end - start, first=start, step=1, comm=mat.getComm())
    scatter = PETSc.Scatter().create(template, is_from, x_old, is_to)
    for obj in (is_from, is_to, template):
        obj.destroy()
    pc = PETSc.PC().createPython(_Permuted(old, scatter, x_old, y_old), comm=mat.getComm())
    ksp = PETSc.KSP().create(comm=mat.getComm())
    ksp.setType("preonly")
    ksp.setPC(pc)
    pc.destroy()
    ksp.setOperators(mat, mat)
    ksp.setUp()
    return ksp


__all__ = ["CarriedPreconditioner", "GROWTH", "MAX_AGE", "permutation_to_previous", "permuted_ksp"]
