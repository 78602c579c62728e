"""Sequences of snapshot files (plain Python, h5py and NumPy; no MPI): which files a
``particles.path`` names, and their order, for the ``series`` command.

A path names a sequence when it is a glob (``run/*.hdf5``: ``*``, ``?`` or ``[`` in it, and no
file of that name) or a folder; a plain file is a series of one.  Of what a glob or a folder
matches, the particle files are those with a known extension (``PARTICLE_EXTENSIONS``: PySPH's
``.hdf5``/``.npz``, DualSPHysics' ``Part_*.vtk`` and ``Part*.csv``, SPHinXsys' ``.vtp``, meshio's
``.vtu``, ...); the others (PySPH's ``*.info`` and ``*.log``, a case file, a README) are skipped
and counted.  The particle files must be of one format and one name pattern (their names with
the digits taken out: ``Part_####.vtk``): a folder holding two sequences (SPHinXsys'
``SPHBody_Water_*.vtp`` and ``SPHBody_Wall_*.vtp``) is refused, naming the patterns, so that a
glob picks one.

Order: by simulation time when every file states it (PySPH's ``solver_data`` attribute ``t``,
read without the arrays), else by the integers in the file names (natural sort:
``Part_0010.vtk`` after ``Part_0009.vtk``, ``snap_10`` after ``snap_9``).  ``times`` holds the
stated times (NaN for a file that does not state one: then every time is NaN).

Errors are one-line ``ParticleFileError`` (key ``path``): no file matches, formats mixed,
several name patterns.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

#: Extensions of particle files, and the format each names (one format to a sequence).
PARTICLE_EXTENSIONS = {
    ".hdf5": "HDF5", ".h5": "HDF5", ".npz": "PySPH npz", ".vtk": "legacy VTK", ".vtp": "VTK XML PolyData",
    ".vtu": "VTU", ".csv": "CSV", ".xdmf": "XDMF", ".xmf": "XDMF",
}
BY_TIME = "time"
BY_NAME = "name"
ORDERINGS = {BY_TIME: "by simulation time (the t every file states: PySPH solver_data)",
             BY_NAME: "by the integers in the file names (natural sort; the files state no time)"}
_MAGIC = re.compile(r"[*?[]")


@dataclass(frozen=True)
class Snapshots:
    """The files of a sequence in order (absolute paths), the time each states (NaN: none), how
    they were ordered (``BY_TIME`` or ``BY_NAME``), and the files matched but skipped."""

    pattern: str
    files: tuple
    times: tuple
    ordering: str
    skipped: tuple = ()

    def __len__(self) -> int:
        return len(self.files)

    @property
    def ordering_text(self) -> str:
        return ORDERINGS[self.ordering]


def is_sequence(path: str) -> bool:
    """True when ``path`` names a sequence (a folder, or a glob that is not itself a file)."""
    return os.path.isdir(path) or (bool(_MAGIC.search(path)) and not os.path.isfile(path))


def matching_files(path: str) -> tuple[list, list]:
    """(particle files, other files skipped) that ``path`` (a file, glob or folder) matches,
    unordered; a plain file is taken whatever its extension (the readers find its format)."""
    if os.path.isfile(path):
        return [os.path.abspath(path)], []
    if os.path.isdir(path):
        names = [os.path.join(path, f) for f in os.listdir(path)]
    elif _MAGIC.search(path):
        import glob

        names = glob.glob(path)
    else:
        return [], []
    names = sorted(os.path.abspath(f) for f in names if os.path.isfile(f))
    taken = [f for f in names if _extension(f) in PARTICLE_EXTENSIONS]
    return taken, [f for f in names if f not in taken]


def find_snapshots(path: str, shown: str | None = None) -> Snapshots:
    """The ``Snapshots`` of ``path`` (a file, a glob or a folder), ordered as the module says;
    ``shown`` is the path as the user wrote it, for the messages."""
    from .base import ParticleFileError

    shown = shown or path
    files, skipped = matching_files(path)
    if not files:
        what = "the folder" if os.path.isdir(path) else "the pattern"
        others = f" ({len(skipped)} other files: {_extensions(skipped)})" if skipped else ""
        raise ParticleFileError(f"{shown}: {what} matches no particle file{others}; particle files end in "
                                f"{', '.join(sorted(PARTICLE_EXTENSIONS))}")
    if len(files) > 1:
        formats = sorted({PARTICLE_EXTENSIONS[_extension(f)] for f in files})
        if len(formats) > 1:
            counts = ", ".join(f"{sum(PARTICLE_EXTENSIONS[_extension(f)] == k for f in files)} {k}" for k in formats)
            raise ParticleFileError(f"{shown}: files of mixed formats ({counts}): a series is of one format; name "
                                    "one with a glob (e.g. *.hdf5)")
        stems = sorted({name_pattern(f) for f in files})
        if len(stems) > 1:
            raise ParticleFileError(f"{shown}: files of {len(stems)} name patterns ({', '.join(stems[:4])}"
                                    f"{', ...' if len(stems) > 4 else ''}): more than one sequence; name one with "
                                    "a glob")
    times = [stated_time(f) for f in files]
    if all(t is not None for t in times):
        order = sorted(range(len(files)), key=lambda i: (times[i], natural_key(files[i])))
        ordering = BY_TIME
    else:
        order = sorted(range(len(files)), key=lambda i: natural_key(files[i]))
        ordering, times = BY_NAME, [None] * len(files)
    return Snapshots(shown, tuple(files[i] for i in order),
                     tuple(math.nan if times[i] is None else times[i] for i in order), ordering, tuple(skipped))


def natural_key(path: str) -> list:
    """The sort key of a file name with its digit runs as integers (``snap_9`` < ``snap_10``)."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", os.path.basename(path))]


def name_pattern(path: str) -> str:
    """A file name with each run of digits as ``#``: the files of one sequence share it."""
    return re.sub(r"\d+", "#", os.path.basename(path))


def stated_time(path: str) -> float | None:
    """The simulation time a file states, read without its arrays: PySPH HDF5's
    ``solver_data`` attribute ``t``, or an npz file's ``solver_data['t']``; None otherwise (other
    formats, or a file that cannot be read: its reader will say why when it is run)."""
    ext = _extension(path)
    try:
        if ext in (".hdf5", ".h5"):
            import h5py

            with h5py.File(path, "r") as f:
                if "solver_data" in f and "t" in f["solver_data"].attrs:
                    return float(f["solver_data"].attrs["t"])
        elif ext == ".npz":
            import numpy as np

            with np.load(path, allow_pickle=True, encoding="bytes") as data:
                if "solver_data" in data.files:
                    solver = data["solver_data"]
                    solver = solver.item() if getattr(solver, "dtype", None) == object else solver
                    if isinstance(solver, dict):
                        t = solver.get("t", solver.get(b"t"))
                        return None if t is None else float(t)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return None


def _extension(path: str) -> str:
    return os.path.splitext(path)[1].lower()


def _extensions(paths) -> str:
    found = sorted({_extension(p) or "no extension" for p in paths})
    return ", ".join(found[:6]) + (", ..." if len(found) > 6 else "")
