"""Particle sets (plain NumPy/SciPy, no PETSc or MPI).

A particle set is addressed by *global index* ``0 .. N-1``; every set answers for any index
range, so a rank can generate (or read) its own particles and the halo around them.

The interface every kind of set offers (``Lattice``, ``FileParticles``, ``TaylorGreenParticles``,
``ShiftedParticles``, ``FluidAndWalls``):

===============================================  ==========================================================
``dim``                                          space dimension d
``n_particles``                                  N
``spacing``                                      δr (the smoothing length is h = (h/δr) δr)
``periodic``                                     True when the set lives in a periodic box
``box``                                          the periodic box's side lengths (origin 0), or None
``extent``                                       side lengths: the box, or the bounding box of the points
``is_perfect_periodic_lattice``                  True when the exact lattice theory (Eq. (20)) applies
``is_perfect_lattice``                           True for a lattice without jitter, periodic or not
``is_lattice``                                   True for a lattice, perfect or jittered, periodic or not
``is_strongly_jittered``                         True for a lattice jittered by at least ``STRONG_JITTER`` δr
``positions(indices) -> (len, d) array``         positions of these global indices (inside the box)
``volumes(indices) -> (len,) array``             the particle volumes V_b of these global indices
``uniform_volume -> float | None``               the volume all particles share (δr^d for uniform
                                                 volumes), None when they differ
``volume -> float``                              ``uniform_volume``, kept for the constant-volume assembly;
                                                 raises ``NonUniformVolumeError`` (a ValueError) when the
                                                 volumes differ
``neighbour_candidates(start, end, radius)``     sorted global indices of every particle that may lie within
                                                 ``radius`` (minimum image) of a particle in [start, end),
                                                 those included (a superset: the assembly filters)
``walls``                                        the walls (``Walls``: model, sides, the box's lengths), or None
``wall_particles(layers) -> (n_w, d) array``     extrapolated walls: the wall particles' positions (a
                                                 lattice continued ``layers`` cells; a file's own)
``wall_volumes(layers) -> (n_w,) array``         their volumes V_w (files: their own by ``volumes``; a set
                                                 without it: δr^d)
===============================================  ==========================================================

Sets held whole on every rank (files, generated sets) also have ``source_index`` (the index of
each particle in the file, or its starting lattice site) and ``summary`` (one line on how the
set was made, for the pipeline to print).  Every set has ``identity``: each particle's identity
across the snapshots of a series, in global order (a file's id field, ``IDENTITY_FIELDS``: PySPH
``gid``, DualSPHysics ``Idp``, SPHinXsys ``OriginalParticle_ID``; a generated set's starting
lattice site), or None (lattices, files without one): ``solve/warm.py`` then maps by position.

Rooms: ``lattice`` (Bravais lattices and jitter), ``readers`` (files: PySPH HDF5/npz, meshio
formats, CSV), ``file_walls`` (a file's walls: its wall particles from an array, a field or a
second file), ``generators`` (Taylor–Green advection, Fickian shifting), ``walled`` (a fluid set
and its wall particles as one set of unknowns, ``FluidAndWalls``: the ``unknowns`` wall model),
``sequences`` (the files of a series of snapshots: a glob or a folder, ordered by their
stated time or the numbers in their names), ``matrix_files`` (a
user's own matrix file: format detection, Matrix Market headers, positions; the PETSc side is
``solve/petsc/matrix_files.py``), ``base`` (what they share, the walls as data).  ``from sph_slepc.particles import X`` works for every public name.

May import: ``sph_slepc.kernels`` (the shifting generator's kernel) and nothing else of the
package; a reader of a user's own format goes in ``readers`` (or a room beside it).
"""
from .base import (
    WALL_MODELS,
    WALL_SIDES,
    NonUniformVolumeError,
    ParticleFileError,
    PointSet,
    box_candidates,
    coincident_pair,
    indexed_random,
    morton_order,
    outside_box,
    ownership_range,
    periodic_difference,
    uniform_ball,
    Walls,
    wrap_into_box,
)
from .file_walls import WALL_SOURCES, FileWalls
from .generators import (
    TAYLOR_GREEN_STEPS_PER_TIME,
    ShiftedParticles,
    TaylorGreenParticles,
    rk4,
    taylor_green_velocity,
)
from .lattice import PACKINGS, Lattice
from .walled import FluidAndWalls
from .sequences import Snapshots, find_snapshots, is_sequence, matching_files
from .readers import (
    AXES,
    DENSITY_FIELDS,
    FILE_FORMATS,
    IDENTITY_FIELDS,
    MASS_FIELDS,
    OUTSIDE_BOX,
    FileParticles,
    RawParticles,
    detect_format,
    select_axes,
    read_csv,
    read_meshio,
    read_pysph_hdf5,
    read_pysph_npz,
    read_raw,
)

__all__ = [
    "WALL_MODELS", "WALL_SIDES", "Walls", "WALL_SOURCES", "FileWalls",
    "AXES", "DENSITY_FIELDS", "FILE_FORMATS", "IDENTITY_FIELDS", "MASS_FIELDS", "OUTSIDE_BOX", "PACKINGS",
    "FileParticles", "FluidAndWalls", "Lattice", "NonUniformVolumeError", "ParticleFileError", "PointSet",
    "RawParticles", "box_candidates", "coincident_pair", "detect_format", "indexed_random",
    "morton_order", "outside_box", "ownership_range", "periodic_difference", "read_csv",
    "read_meshio", "read_pysph_hdf5", "read_pysph_npz", "read_raw", "select_axes", "uniform_ball",
    "wrap_into_box", "ShiftedParticles", "TaylorGreenParticles", "TAYLOR_GREEN_STEPS_PER_TIME", "rk4",
    "taylor_green_velocity", "Snapshots", "find_snapshots", "is_sequence", "matching_files",
]
