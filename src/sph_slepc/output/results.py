"""The results of a run, and their HDF5 file (layout: docs/results-file.md).

The file is written by one process to ``FILE.tmp-PID`` and renamed over ``FILE``, so a run that
fails leaves an earlier results file as it was.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass, field

import h5py
import numpy as np

from .. import __version__


@dataclass
class Results:
    """Everything a run computed; arrays are global (gathered), the same on every rank except
    ``positions``, ``volumes``, ``surface``, ``is_wall`` and ``eigenvectors``, which only the root rank holds."""

    case_name: str
    case_text: str
    n_particles: int
    dim: int
    mpi_size: int
    kernel: str
    h_over_dr: float
    spacing: float
    sigma: float
    F_inf: float
    periodic: bool
    n_components: int
    nnz: int
    operator: str  # "deflated" (-L, null space removed), "pinned" (particle 0 removed), "dirichlet", or the wall model
    positions: np.ndarray | None = None
    volumes: np.ndarray | None = None
    source_index: np.ndarray | None = None  # file sets: the file's index of each particle
    surface: np.ndarray | None = None  # free_surface: dirichlet: the particles with p = 0
    n_surface: int = 0
    free_surface: str = "neumann"  # non-periodic sets: neumann (rows as they are) or dirichlet
    surface_rule: str = ""  # how the Dirichlet particles were found
    walls: str = ""  # the walls, e.g. "mirror walls on x-, x+, y-" ("" without)
    wall_source: str = ""  # a file's wall particles: "array solid", "field Type in {0, 1}", "file walls.csv"
    n_wall_particles: int = -1  # extrapolated walls: the wall particles (-1: none)
    n_wall_particles_used: int = -1  # those with fluid within their support (the others left out)
    n_fluid: int = -1  # wall particles as unknowns: the fluid's and the walls' counts (-1, 0 without)
    n_wall: int = 0
    is_wall: np.ndarray | None = None  # wall particles as unknowns: True at the wall particles
    lambda_min: float = float("nan")
    lambda_max: float = float("nan")
    condition_number: float = float("nan")
    condition_number_error_estimate: float = float("nan")  # relative: sum of the two ends'
    # a non-symmetric operator: κ₂ = σ_max/σ_min (σ_min past the null space), ‖A − Aᵀ‖_F/‖A‖_F
    condition_number_2: float = float("nan")
    condition_number_2_error_estimate: float = float("nan")
    asymmetry: float = float("nan")
    symmetric: bool = True
    values_from: str = "numerical"  # or "theory": a perfect periodic lattice's exact values, none computed
    solves: dict = field(default_factory=dict)  # name -> EigenSolve.as_dict()
    eigenvalues: np.ndarray | None = None  # full spectrum, ascending
    density: dict | None = None  # {"x": ..., "density": ..., "moments": ..., ...}
    theory: dict | None = None  # lattice_summary() values
    eigenvalues_exact: np.ndarray | None = None
    theory_modes: dict = field(default_factory=dict)  # per exact eigenvalue: wave_numbers, eigenvalues_eq29
    eigenvectors: dict = field(default_factory=dict)  # name -> (N,) array
    timings: dict = field(default_factory=dict)  # stage -> seconds (max over ranks)
    ghosts: list = field(default_factory=list)  # per rank: ghost entries a product of -L receives (its halo)
    preconditioned: dict = field(default_factory=dict)  # name -> PreconditionedResult.as_dict()
    versions: dict = field(default_factory=dict)
    kappa_lower_bound: float = float("nan")  # max D over the smallest indicator quotient: κ ≥ (κ₂ ≥, non-symmetric)
    n_detached: int = 0  # the particles of the nearly detached particle or group warned about (0: none)
    warm_started: int = 0  # a series' snapshot: its solves started from 0 (cold), 1 or 2 earlier snapshots (not written)
    carried: object = None  # what a series' next snapshot starts from (solve.warm.Carried; not written)


def _attr(value):
    return np.nan if value is None else value


@contextmanager
def replacing(path: str):
    """Yield a temporary file name beside ``path``, renamed over ``path`` if the block succeeds
    (removed if it fails: an earlier ``path`` stays as it was)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, f".{os.path.basename(path)}.tmp-{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_results(results: Results, path: str) -> None:
    """Write ``results`` to ``path`` atomically (temporary file, then rename)."""
    write_atomically(path, _fill, results)


def write_versions(attrs, versions: dict) -> None:
    """sph_slepc's version and the stack's (``versions``: name -> version) as ``{name}_version``
    attributes of a results or series file."""
    attrs["sph_slepc_version"] = __version__
    for key, value in versions.items():
        attrs[f"{key}_version"] = value


def write_atomically(path: str, fill, what) -> None:
    """``fill(h5py_file, what)`` into a temporary HDF5 file renamed over ``path`` (``replacing``)."""
    with replacing(path) as tmp:
        with h5py.File(tmp, "w") as f:
            fill(f, what)


def _fill(f: h5py.File, r: Results) -> None:
    a = f.attrs
    a["lambda_min"] = r.lambda_min
    a["lambda_max"] = r.lambda_max
    a["condition_number"] = r.condition_number
    a["condition_number_error_estimate"] = r.condition_number_error_estimate
    a["values_from"] = r.values_from
    a["symmetric"] = r.symmetric
    if not r.symmetric:
        a["condition_number_2"] = r.condition_number_2
        a["condition_number_2_error_estimate"] = r.condition_number_2_error_estimate
        a["asymmetry"] = r.asymmetry
    a["n_particles"] = r.n_particles
    a["dim"] = r.dim
    a["mpi_size"] = r.mpi_size
    a["case"] = r.case_text
    a["case_name"] = r.case_name
    a["kernel"] = r.kernel
    a["h_over_dr"] = r.h_over_dr
    a["spacing"] = r.spacing
    a["sigma"] = r.sigma
    a["F_inf"] = r.F_inf
    a["periodic"] = r.periodic
    a["n_components"] = r.n_components
    a["nnz"] = r.nnz
    a["operator"] = r.operator
    if not r.periodic:
        a["free_surface"] = r.free_surface
        if r.surface is not None:
            a["surface_rule"] = r.surface_rule
            a["n_surface"] = r.n_surface
    if np.isfinite(r.kappa_lower_bound):
        a["kappa_lower_bound"] = r.kappa_lower_bound
        a["n_detached"] = r.n_detached
    if r.walls:
        a["walls"] = r.walls
    if r.wall_source:
        a["wall_source"] = r.wall_source
    if r.n_wall_particles >= 0:
        a["n_wall_particles"] = r.n_wall_particles
        a["n_wall_particles_used"] = r.n_wall_particles_used
    if r.is_wall is not None or r.n_fluid >= 0:
        a["n_fluid"] = r.n_fluid
        a["n_wall"] = r.n_wall
    write_versions(a, r.versions)

    p = f.create_group("particles")
    if r.positions is not None:
        p.create_dataset("positions", data=r.positions)
        p.create_dataset("volumes", data=r.volumes)
        if r.source_index is not None:
            p.create_dataset("source_index", data=r.source_index)
        if r.surface is not None:
            p.create_dataset("surface", data=r.surface.astype(np.int8))
        if r.is_wall is not None:
            p.create_dataset("is_wall", data=r.is_wall.astype(np.int8))

    s = f.create_group("solver")
    for name, solve in r.solves.items():
        g = s.create_group(name)
        for key, value in solve.items():
            g.attrs[key] = value
    t = s.create_group("timings")
    for key, value in r.timings.items():
        t.attrs[key] = value

    if r.preconditioned:
        g = f.create_group("preconditioned")
        for name, values in r.preconditioned.items():
            g.create_group(name).attrs.update(values)
    if r.eigenvalues is not None:
        f.create_group("spectrum").create_dataset("eigenvalues", data=r.eigenvalues)
    if r.density is not None:
        g = f.require_group("spectrum").create_group("density")
        for key, value in r.density.items():
            if isinstance(value, np.ndarray):
                g.create_dataset(key, data=value)
            else:
                g.attrs[key] = value
    if r.theory is not None:
        g = f.create_group("theory")
        for key, value in r.theory.items():
            if np.isscalar(value) or value is None:
                g.attrs[key] = _attr(value)
            elif isinstance(value, np.ndarray):
                g.attrs[key] = value
        if r.eigenvalues_exact is not None:
            g.create_dataset("eigenvalues_exact", data=r.eigenvalues_exact)
        for key, values in r.theory_modes.items():
            g.create_dataset(key, data=values)
    if r.eigenvectors:
        g = f.create_group("eigenvectors")
        for name, vec in r.eigenvectors.items():
            g.create_dataset(name, data=vec)


def read_results(path: str) -> dict:
    """The results file as a nested dict of attributes and arrays (for tests and plots)."""

    def walk(node):
        out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in node.attrs.items()}
        for key, item in node.items():
            out[key] = walk(item) if isinstance(item, h5py.Group) else item[()]
        return out

    with h5py.File(path, "r") as f:
        return walk(f)
