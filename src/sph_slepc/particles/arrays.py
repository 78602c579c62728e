"""Particles given as NumPy arrays (the Python API, ``sph_slepc.from_arrays``): a
``FileParticles`` whose "file" is held in memory, so that the arrays go through the same checks
(finite, no two particles at one position, positive volumes), the same Morton order and the same
walls and fields as a snapshot read from disk (plain NumPy, no MPI).

The positions are ``(N, dim)``; ``fields`` are per-particle arrays of length N (a volume field,
the flags of wall particles, a free-surface criterion, a PPE right-hand side), named as a file's
fields are and chosen by the same keys (``volumes``, ``walls.field``, ``surface_criterion``,
``solve.ppe.rhs``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ParticleFileError
from .readers import FileParticles, RawParticles

#: The name the arrays go by in messages and in the results (``particles.path``).
ARRAYS_PATH = "<arrays>"


def raw_from_arrays(positions, fields: dict | None = None, time: float | None = None) -> RawParticles:
    """``RawParticles`` of ``positions`` (N × d, d ≤ 3; the coordinates past d are 0, as a file
    without them) and ``fields`` (name -> N values); ParticleFileError on shapes that do not fit."""
    x = np.asarray(positions, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or not 1 <= x.shape[1] <= 3 or len(x) == 0:
        raise ParticleFileError(f"{ARRAYS_PATH}: positions: an (N, d) array with N ≥ 1 and d in 1, 2, 3, "
                                f"not shape {np.shape(positions)}", key="path")
    points = np.zeros((len(x), 3))
    points[:, : x.shape[1]] = x
    out = {}
    for name, values in (fields or {}).items():
        v = np.asarray(values)
        if v.shape != (len(x),) or not np.issubdtype(v.dtype, np.number):
            raise ParticleFileError(f"{ARRAYS_PATH}: field {name!r}: {len(x)} numbers, one a particle, not shape "
                                    f"{v.shape} of {v.dtype}", key="path")
        out[str(name)] = v.astype(float)
    missing = tuple("xyz"[k] for k in range(x.shape[1], 3))
    return RawParticles(points, out, "NumPy arrays", time, None, 0, None, missing)


@dataclass(frozen=True, eq=False)
class ArrayParticles(FileParticles):
    """``ArrayParticles(ARRAYS_PATH, dim, spacing, box_lengths, volume_source, ..., raw=...)``:
    the set of ``FileParticles`` with ``raw`` (``raw_from_arrays``) in place of the file."""

    raw: RawParticles | None = None

    def _raw(self) -> RawParticles:
        return self.raw
