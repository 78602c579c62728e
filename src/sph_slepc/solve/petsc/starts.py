"""The starting vectors of the λ_min solve: the lowest modes of -Δ in the box the unknowns fill
(``theory/box_modes.py``), as PETSc vectors of the operator's rows; how near a start is."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ...theory.box_modes import face_modes, lowest_box_modes


def box_of_unknowns(case, unknowns: np.ndarray, comm: MPI.Comm) -> tuple[np.ndarray, np.ndarray]:
    """(lower corner, side lengths) of the box the unknowns fill: the periodic box, or their
    bounding box widened by δr (Neumann: each particle's volume, so n δr for a lattice) or by
    2 δr (Dirichlet: the p = 0 particles one δr beyond the last unknowns); a walled face is the
    wall's plane, or with wall particles as unknowns (``unknowns``) half a spacing beyond their
    outer layer (its truncated support: a Neumann face of the set of fluid and wall)."""
    particles = case.particles
    if particles.periodic:
        return np.zeros(particles.dim), np.asarray(particles.box, dtype=float)
    lo = unknowns.min(0) if len(unknowns) else np.full(particles.dim, np.inf)
    hi = unknowns.max(0) if len(unknowns) else np.full(particles.dim, -np.inf)
    comm.Allreduce(MPI.IN_PLACE, lo, op=MPI.MIN)
    comm.Allreduce(MPI.IN_PLACE, hi, op=MPI.MAX)
    margin = (1.0 if case.surface.dirichlet else 0.5) * particles.spacing
    lo, hi = lo - margin, hi + margin
    walls = particles.walls
    if walls is not None:
        unknowns, neumann = walls.model == "unknowns", margin - 0.5 * particles.spacing
        for axis, length in enumerate(walls.lengths):
            lower, upper = walls.walled(axis)
            if lower:
                lo[axis] = lo[axis] + neumann if unknowns else 0.0
            if upper:
                hi[axis] = hi[axis] - neumann if unknowns else length
    return lo, hi - lo


def box_faces(case) -> list:
    """The condition on each face of the box of the unknowns, axis by axis ((lower, upper) of
    ``box_modes.FACES``, or "periodic"): a wall's is p' = 0, a free face's the case's."""
    particles = case.particles
    if particles.periodic:
        return ["periodic"] * particles.dim
    free, walls = case.surface.condition, particles.walls
    if walls is None:
        return [(free, free)] * particles.dim
    return [tuple("neumann" if walled else free for walled in walls.walled(axis)) for axis in range(particles.dim)]


def starting_modes(case, operator: PETSc.Mat, unknowns: np.ndarray, weights, comm: MPI.Comm) -> list:
    """The λ_min solve's starting vectors: ``theory.box_modes.lowest_box_modes`` of the box of the
    unknowns (periodic, Neumann or Dirichlet as the case is; with walls ``face_modes``, a
    condition a face) at this rank's unknowns, times V^½ (``weights``) for the symmetrised S."""
    lower, lengths = box_of_unknowns(case, unknowns, comm)
    if case.particles.walls is not None:  # a condition a face: the lowest d + 1 modes
        modes = face_modes(unknowns, lower, lengths, box_faces(case), case.particles.dim + 1)
    else:
        kind = "periodic" if case.particles.periodic else case.surface.condition
        modes = lowest_box_modes(unknowns, lower, lengths, kind)
    if weights is not None:
        modes = modes * np.asarray(weights)[:, None]
    out = []
    for column in modes.T:
        v = operator.createVecRight()
        v.setArray(np.ascontiguousarray(column))
        out.append(v)
    return out


def rayleigh_residual(mat: PETSc.Mat, x: PETSc.Vec) -> float:
    """‖A x − θ x‖ / (|θ| ‖x‖) with θ = xᵀAx / xᵀx, the Rayleigh quotient (0-safe: inf for x = 0
    or θ = 0)."""
    y = x.duplicate()
    mat.mult(x, y)
    norm2 = x.dot(x)
    theta = x.dot(y) / norm2 if norm2 > 0.0 else 0.0
    y.axpy(-theta, x)
    scale = abs(theta) * np.sqrt(norm2)
    residual = y.norm() / scale if scale > 0.0 else np.inf
    y.destroy()
    return float(residual)
