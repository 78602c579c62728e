"""Particle sets for ``run``, as the ``particles`` section of a case (``docs/case-file.md``) and,
for NumPy arrays, what stands for their file; plain NumPy, no PETSc."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import CaseError
from ..particles import ParticleFileError
from ..particles.arrays import ARRAYS_PATH, raw_from_arrays

#: The field the arrays' own volumes go by (``volumes=`` of ``from_arrays``).
VOLUME_FIELD = "volume"
#: The field flagging the wall particles given to ``from_arrays`` (1: wall, 0: fluid).
WALL_FIELD = "is_wall"
#: The field the arrays' identities go by (``identity=`` of ``from_arrays``; the first of
#: ``particles.IDENTITY_FIELDS``).
IDENTITY_FIELD = "gid"


@dataclass(frozen=True)
class ParticleSpec:
    """A particle set for ``run``: the ``particles`` section of a case file (``section``) and,
    for arrays, what stands for their file (``particles.arrays.raw_from_arrays``)."""

    section: dict
    arrays: object = None


def from_arrays(positions, spacing: float, *, volumes=None, box=None, walls: str | dict | None = None,
                wall_positions=None, wall_volumes=None, fields: dict | None = None, identity=None,
                **keys) -> ParticleSpec:
    """Particles at ``positions`` (N × d) with spacing δr (h = (h/δr) δr) and volumes V_b
    (``volumes``: N values, or None for δr^d); ``box`` (side lengths, origin 0) makes the set
    periodic, or with ``walls`` (``"mirror"``, ``"extrapolated"``, ``"unknowns"`` or a dict of
    ``particles.walls``) is the box whose faces are walls; the wall particles of the last two are
    ``wall_positions`` (and ``wall_volumes``).  ``fields`` are per-particle values named by other
    keys (``surface_criterion``, ``solve.ppe.rhs``); ``identity`` (N distinct integers, as PySPH's
    ``gid``) names each particle across the snapshots of ``run_series``; ``keys`` are further
    ``particles`` keys of a ``kind: file`` case (``free_surface="dirichlet"``, ``axes``, ...)."""
    x = np.asarray(positions, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    n, dim = len(x), x.shape[1] if x.ndim == 2 else 0
    named = {k: np.asarray(v) for k, v in (fields or {}).items()}
    if identity is not None:
        named[IDENTITY_FIELD] = np.asarray(identity)
    section = {"kind": "file", "path": ARRAYS_PATH, "dim": dim, "spacing": spacing, **keys}
    if volumes is not None:
        named[VOLUME_FIELD] = np.broadcast_to(np.asarray(volumes, dtype=float), (n,))
        section["volumes"] = VOLUME_FIELD
    if box is not None:
        section["box"] = [float(b) for b in np.atleast_1d(box)]
    if walls is not None:
        section["walls"] = {"model": walls} if isinstance(walls, str) else dict(walls)
    if wall_positions is not None:
        w = np.asarray(wall_positions, dtype=float).reshape(-1, max(dim, 1))
        x = np.concatenate([x, w])
        named = {k: np.concatenate([v, np.zeros(len(w))]) for k, v in named.items()}
        if VOLUME_FIELD in named:
            if wall_volumes is None:
                raise CaseError(f"{ARRAYS_PATH}: wall_volumes: the fluid has its own volumes, so the wall particles "
                                "need theirs (N_w values)")
            named[VOLUME_FIELD][n:] = np.broadcast_to(np.asarray(wall_volumes, dtype=float), (len(w),))
        named[WALL_FIELD] = np.concatenate([np.zeros(n), np.ones(len(w))])
        section.setdefault("walls", {}).update({"field": WALL_FIELD, "values": [1]})
    try:
        arrays = raw_from_arrays(x, named)
    except ParticleFileError as exc:
        raise CaseError(str(exc)) from None
    return ParticleSpec(section, arrays)


def from_file(path: str, dim: int, spacing: float, **keys) -> ParticleSpec:
    """The particles of a snapshot file (PySPH, DualSPHysics, SPHinXsys, CSV, meshio), with the
    ``particles`` keys of a ``kind: file`` case (``volumes="m/rho"``, ``box``, ``array``,
    ``walls``, ``free_surface``, ...; ``docs/case-file.md``)."""
    return ParticleSpec({"kind": "file", "path": str(path), "dim": dim, "spacing": spacing, **keys})


def lattice(dim: int, n: int, **keys) -> ParticleSpec:
    """A lattice of n cells a side (``particles`` keys of ``kind: lattice``: ``spacing``,
    ``periodic``, ``packing``, ``jitter``, ``seed``, ``walls``, ``free_surface``, ...)."""
    return ParticleSpec({"kind": "lattice", "dim": dim, "n": n, **keys})


