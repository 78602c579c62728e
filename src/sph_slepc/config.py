"""Case files: parsed and validated once, into typed objects, before any heavy work.

``SCHEMA`` below is the one place where the keys, their types, ranges and defaults are
defined; ``case_file_reference`` renders it as ``docs/case-file.md`` (``python
docs/make_case_file.py``; a test checks that the committed file is the generated one).  Every error is a
``CaseError`` whose message is one line: ``FILE: KEY: what is wrong (what is allowed)``.
Relative paths of particle files are taken from the case file's folder; the output file is
relative to the working directory.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
import yaml

from .kernels import KERNEL_NAMES, make_kernel
from .operator.surface import SURFACE_CRITERIA, default_threshold
from .operator.walls import wall_layers
from .solve.methods import DAVIDSON_ABOVE_KAPPA, LAMBDA_MAX_METHODS, LAMBDA_MIN_METHODS, LAMBDA_MIN_NCV
from .solve.preconditioners import PRECONDITIONERS
from .particles.matrix_files import MATRIX_FORMATS, NULL_SPACE_MODES, MatrixParticles
from .particles import (
    AXES,
    FILE_FORMATS,
    OUTSIDE_BOX,
    PACKINGS,
    WALL_MODELS,
    WALL_SIDES,
    WALL_SOURCES,
    FileParticles,
    FileWalls,
    FluidAndWalls,
    Lattice,
    ShiftedParticles,
    Snapshots,
    TaylorGreenParticles,
    find_snapshots,
    is_sequence,
    matching_files,
)
from .particles.arrays import ARRAYS_PATH, ArrayParticles

SPECTRUM_MODES = ("none", "full", "density")
CONSTANT_MODES = ("deflate", "pin")
THEORY_MODES = ("auto", "off")
FREE_SURFACE_CONDITIONS = ("neumann", "dirichlet")
PARTICLE_KINDS = ("lattice", "file", "taylor-green", "shifted", "matrix")

#: True: -L is assembled with per-particle volumes (the symmetrised S = D − V^½ G V^½ from
#: ``particles.volumes(indices)``, see ``laplacian``); False would refuse sets whose volumes differ.
PER_PARTICLE_VOLUMES_ASSEMBLED = True

#: Largest N for which ``spectrum: full`` is allowed (dense LAPACK: 8 N² bytes, O(N³) time).
FULL_SPECTRUM_MAX = 12000


class CaseError(ValueError):
    """A case file that cannot be run; the message is one line naming file and key."""


@dataclass(frozen=True)
class KernelSpec:
    name: str = "wendland-c2"
    h_over_dr: float = 2.0


@dataclass(frozen=True)
class DensitySpec:
    """Spectral density by the kernel polynomial method (Chebyshev moments, Jackson damping)."""

    moments: int = 200
    vectors: int = 20
    points: int = 400
    seed: int = 0


@dataclass(frozen=True)
class PPESpec:
    """The pressure Poisson solve of the preconditioner study: CG on -L p = b to ``rtol``."""

    rhs: str = "random"  # random (seeded by global index) or a point field of the particle file
    seed: int = 0
    rtol: float = 1.0e-8


@dataclass(frozen=True)
class SolveSpec:
    extremes: bool = True
    spectrum: str = "none"
    tol: float = 1.0e-10
    constant_mode: str = "deflate"
    lambda_min_method: str = "auto"
    lambda_max_method: str = "auto"
    max_steps: int = 100000
    lambda_min_nev: int = 0
    lambda_max_nev: int = 0
    lambda_min_ncv: int = 0
    lambda_max_ncv: int = 40
    lambda_min_pc_moment: float = 0.7
    density: DensitySpec = field(default_factory=DensitySpec)
    preconditioners: tuple = ()
    ppe: PPESpec = field(default_factory=PPESpec)


@dataclass(frozen=True)
class SurfaceSpec:
    """The free surface of a non-periodic set: ``neumann`` (the paper's: the rows as they are, edge
    particles just miss neighbours) or ``dirichlet`` (p = 0 on the surface particles, as ISPH codes
    impose it: their rows and columns are removed).  Surface particles are those whose
    ``criterion`` measure (``operator/surface.py``) is below ``threshold`` (None: its default), or, for
    files, whose field ``criterion`` is non-zero."""

    condition: str = "neumann"
    criterion: str = "divergence"
    threshold: float | None = None

    @property
    def dirichlet(self) -> bool:
        return self.condition == "dirichlet"

    @property
    def by_field(self) -> bool:
        """True when ``criterion`` names a flag field of the file, not a measure of ``operator/surface.py``."""
        return self.criterion not in SURFACE_CRITERIA

    def threshold_for(self, dim: int) -> float:
        """The threshold of the measure: the case's, else ``surface.default_threshold``."""
        return self.threshold if self.threshold is not None else default_threshold(self.criterion, dim)

    def rule(self, dim: int) -> str:
        """How the surface particles are found, in words: ``divergence < 1.5``, or the flag field."""
        if self.by_field:
            return f"the field {self.criterion} (non-zero)"
        return f"{self.criterion} < {self.threshold_for(dim):g}"


@dataclass(frozen=True)
class OutputSpec:
    file: str
    eigenvectors: bool = False
    plots: bool = True
    report: bool = True


@dataclass(frozen=True)
class Case:
    path: str
    text: str
    name: str
    particles: Lattice | FileParticles | TaylorGreenParticles | ShiftedParticles | FluidAndWalls
    kernel: KernelSpec
    solve: SolveSpec
    theory: str
    output: OutputSpec
    surface: SurfaceSpec = field(default_factory=SurfaceSpec)

    @property
    def h(self) -> float:
        """Smoothing length h = (h/δr) δr."""
        return self.kernel.h_over_dr * self.particles.spacing


class _Loader(yaml.SafeLoader):
    """YAML as people write numbers: ``1e-10``, ``.5``, ``-2e+3``, ``5.e-3`` are floats, and
    ``1E6`` or ``2.5e3`` (exponent notation of a whole number) are integers, so that they are
    numbers in every numeric key, integer keys included.

    YAML 1.1 (PyYAML) wants a dot and a signed exponent (``1.0e-10``) and reads ``1e-10`` as a
    string; this resolver, tried after the standard ones, takes every decimal float literal.
    """

    def construct_yaml_float(self, node):
        value = super().construct_yaml_float(node)
        text = str(node.value)
        if ("e" in text or "E" in text) and value.is_integer() and abs(value) < 2.0**53:
            return int(value)
        return value


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?$"),
    list("-+0123456789."),
)
_Loader.add_constructor("tag:yaml.org,2002:float", _Loader.construct_yaml_float)


# -- the schema: key -> (checker, default, help).  A default of REQUIRED must be given. -------
REQUIRED = object()


class _Check:
    """Validators that return the value or raise ValueError('what is allowed')."""

    @staticmethod
    def integer(lo=None, hi=None):
        def check(v):
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"must be an integer{_range(lo, hi)}")
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                raise ValueError(f"must be an integer{_range(lo, hi)}")
            return v

        return check

    @staticmethod
    def number(lo=None, hi=None, lo_open=False, hi_open=False):
        def check(v):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"must be a number{_range(lo, hi, lo_open, hi_open)}")
            v = float(v)
            bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
            bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
            if bad_lo or bad_hi or not math.isfinite(v):
                raise ValueError(f"must be a finite number{_range(lo, hi, lo_open, hi_open)}")
            return v

        return check

    @staticmethod
    def boolean(v):
        if not isinstance(v, bool):
            raise ValueError("must be true or false")
        return v

    @staticmethod
    def choice(*allowed):
        def check(v):
            if v not in allowed:
                raise ValueError(f"must be one of {', '.join(map(str, allowed))}")
            return v

        return check

    @staticmethod
    def theory(v):
        # YAML 1.1 reads a bare ``off`` as false (and ``on`` as true)
        v = {False: "off", True: "auto"}.get(v, v) if isinstance(v, bool) else v
        return _Check.choice(*THEORY_MODES)(v)

    @staticmethod
    def string(v):
        if not isinstance(v, str) or not v:
            raise ValueError("must be a non-empty string")
        return v

    @staticmethod
    def names(*allowed):
        def check(v):
            if not isinstance(v, list) or not all(isinstance(x, str) and x in allowed for x in v) or len(set(v)) != len(v):
                raise ValueError(f"must be a list of distinct names from {', '.join(allowed)}")
            return tuple(v)

        return check

    @staticmethod
    def axes(v):
        if v == "auto":
            return v
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x in AXES for x in v) or len(set(v)) != len(v):
            raise ValueError("must be auto or a list of distinct names from x, y, z, one per dimension")
        return tuple(v)

    @staticmethod
    def numbers(v):
        if not isinstance(v, list) or not v or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
        ):
            raise ValueError("must be a non-empty list of finite numbers")
        return tuple(float(x) for x in v)

    @staticmethod
    def lengths(v):
        if not isinstance(v, list) or not v or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 and math.isfinite(x) for x in v
        ):
            raise ValueError("must be a list of positive finite numbers, one per dimension")
        return tuple(float(x) for x in v)


def _range(lo, hi, lo_open=False, hi_open=False):
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" {'>' if lo_open else '≥'} {lo}"
    if lo is None:
        return f" {'<' if hi_open else '≤'} {hi}"
    return f" in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"


C = _Check
SCHEMA: dict[str, dict[str, tuple]] = {
    "": {
        "name": (C.string, None, "case name, used for the default output names; default: the case file's stem"),
        "particles": (dict, REQUIRED, "the particle set"),
        "kernel": (dict, {}, "the smoothing kernel"),
        "solve": (dict, {}, "what to compute"),
        "theory": (C.theory, "auto", "auto: the exact (20) and approximate values beside the numbers when the set is "
                   "a perfect periodic lattice, the free-surface estimate of λ_min for sets with a free surface "
                   "(they never replace a numerical result); off (a bare YAML off is read as off)"),
        "output": (dict, {}, "what to write"),
    },
    "particles": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, "lattice (Bravais lattices, perfect or jittered), file (your "
                 "snapshot), taylor-green (a lattice carried by the Taylor–Green flow) or shifted (a jittered "
                 "lattice after Fickian shifting) or matrix (your PPE's own matrix file); each kind's keys are below"),
    },
    "particles/lattice": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, ""),
        "dim": (C.integer(1, 3), REQUIRED, "space dimension d"),
        "n": (C.integer(2), REQUIRED, "cells per direction; N = (basis size) · n^d"),
        "spacing": (C.number(0, lo_open=True), 1.0, "δr (h = (h/δr) δr); particle volume V = δr^d"),
        "periodic": (C.boolean, True, "false: free-surface boundaries (edge particles just miss neighbours)"),
        "packing": (C.choice(*PACKINGS), "cubic", "cubic (any d), hexagonal (2-D), bcc, fcc (3-D), all at the "
                    "number density 1/δr^d"),
        "jitter": (C.number(0.0, 0.5, hi_open=True), 0.0, "each particle moved uniformly within a ball of radius "
                   "jitter·δr"),
        "seed": (C.integer(0), 0, "seed of the jitter (the same set whatever the number of ranks)"),
        "free_surface": (C.choice(*FREE_SURFACE_CONDITIONS), "neumann", "with periodic: false. neumann: the rows as "
                         "they are, edge particles just miss neighbours (the paper's free surface; the constant mode "
                         "stays and is deflated); dirichlet: p = 0 on the surface particles as ISPH codes impose it: "
                         "their rows and columns are removed, the constant mode is gone and λ_min is the smallest "
                         "eigenvalue of the reduced matrix"),
        "surface_criterion": (C.choice(*SURFACE_CRITERIA), "divergence", "with dirichlet, how the surface is found: "
                              "divergence (∇·r_a = −Σ_b V_b r_ab w'(r_ab), d inside, about d/2 on a flat surface; "
                              "Lee et al. 2008) or kernel-sum (Σ_b V_b W_ab, 1 inside; the particle number density "
                              "of MPS)"),
        "surface_threshold": (C.number(0, lo_open=True), None, "a particle is on the surface when its criterion is "
                              "below this; none: 0.75 d (divergence), 0.97 (kernel-sum) (docs/theory.md, \"Free "
                              "surfaces\", lists which rows of a lattice each default flags)"),
        "walls": (dict, None, "planar walls on faces of the box, with periodic: false (the fluid on the cell "
                  "centres, the walls on the box's faces; the other faces are free surfaces): see particles.walls"),
    },
    "particles/walls": {
        "model": (C.choice(*WALL_MODELS), "mirror", "how the walls are imposed. mirror: every fluid particle near a "
                  "wall has its mirror image across it carrying its own pressure (Neumann ∂p/∂n = 0 by reflection; "
                  "corner images and repeated reflections included), the operator on the fluid symmetric; "
                  "extrapolated: dummy wall particles (the lattice continued across the walls) whose pressure is "
                  "the Shepard average of the fluid around them (Adami et al. 2012), the operator on the fluid "
                  "not symmetric; unknowns: the same wall particles carry pressure unknowns and get the fluid's "
                  "rows, Eqs. (1)-(2) over fluid and wall neighbours (Shao & Lo 2003), the operator on fluid and "
                  "walls symmetric, its outer wall layer truncated (Neumann), the constant its null vector"),
        "sides": (C.names(*WALL_SIDES), None, "the walled faces: x- (x = 0), x+ (x = L), y-, y+, z-, z+; none: all "
                  "faces of the box (a closed box); e.g. [x-, x+, y-] with free_surface: dirichlet is a tank"),
        "layers": (C.integer(0, 20), 0, "extrapolated, unknowns: layers of wall particles; 0: as many as the support "
                   "needs (ceil(R/δr − ½)); lattices only (a file's wall particles are its own)"),
        "array": (C.string, None, "files, extrapolated or unknowns: the wall particles are this PySPH particle array of the "
                  "particle file (e.g. solid, boundary; its real particles), the fluid particles.array; with path, "
                  "the array of that file"),
        "field": (C.string, None, "files, extrapolated or unknowns: the wall particles are those of the particle file (its one "
                  "array) whose field of this name takes one of values, the fluid the others (e.g. a Type field)"),
        "values": (C.numbers, None, "with field: the values that flag a wall particle; none: every non-zero value "
                   "(a flag field, as for surface_criterion)"),
        "path": (C.string, None, "files, extrapolated or unknowns: a second file holding the wall particles, any format "
                 "particles.path takes (relative to the case file)"),
    },
    "particles/file": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, ""),
        "path": (C.string, REQUIRED, "PySPH output (.hdf5, .npz), CSV (.csv, a header naming the columns x, y[, z] "
                 "and fields), legacy VTK POLYDATA (DualSPHysics PartVTK), VTK XML PolyData .vtp (SPHinXsys), or "
                 "any point file meshio reads (.vtu, .vtk, .xdmf, …); relative to the case file; checked: finite, "
                 "no two particles at the same position. For the series command also a glob (run/*.hdf5) or a "
                 "folder of snapshot files, run one after another in time order (docs/series.md)"),
        "dim": (C.integer(1, 3), REQUIRED, "space dimension d: the d coordinates of particles.axes are used; a set "
                "flat in one of them (every particle has the same y, say) is refused: a set of lower dimension"),
        "axes": (C.axes, "auto", "the file's coordinates the set takes (readers keep x, y, z, a coordinate a file "
                 "lacks being 0): auto takes the first d that vary (x, z for a 2-D DualSPHysics run, whose y is "
                 "constant; the log says so); when more vary, the others are dropped with a warning (a "
                 "projection); or d names, e.g. [x, z], taken as given; wall particles take the same; constant: a "
                 "spread ≤ 1e-9 of the set's extent"),
        "spacing": (C.number(0, lo_open=True), REQUIRED, "δr (h = (h/δr) δr); the uniform volume V = δr^d; a "
                    "PySPH file's h array must be h (within 1e-6), unless file_h is ignore"),
        "file_h": (C.choice("check", "ignore"), "check", "a PySPH file's own h array: check (the case's h = "
                   "kernel.h_over_dr × spacing must be it) or ignore (another operator on the code's positions, "
                   "e.g. the paper's kernel and h on a run made with its own; the log says so)"),
        "box": (C.lengths, None, "periodic box side lengths, one per dimension (origin at 0, along particles.axes); "
                "none: a free surface; with walls, the box whose walled faces are the walls (not periodic)"),
        "volumes": (C.string, "uniform", "uniform (V = δr^d), m/rho (V_b = m_b/ρ_b from the fields m/mass and "
                    "rho/rhop/density), A/B (field A over field B), or the name of a field of volumes (all finite "
                    "and > 0); with volumes that differ the matrix solved is the symmetrised S = D − V^½GV^½, "
                    "similar to −L = D − G·diag(V) (docs/theory.md)"),
        "array": (C.string, None, "the PySPH particle array (its real particles, tag 0; remote and ghost copies are "
                  "left out); none: the only one, else fluid"),
        "format": (C.choice(*FILE_FORMATS), "auto", "auto (PySPH from an HDF5 file with a particles group or an "
                   ".npz, CSV from .csv, legacy VTK POLYDATA from its header, .vtp, else meshio), pysph, meshio, "
                   "csv"),
        "outside_box": (C.choice(*OUTSIDE_BOX), "wrap", "particles outside the periodic box: wrap them into it (the "
                        "count is reported), or error"),
        "free_surface": (C.choice(*FREE_SURFACE_CONDITIONS), "neumann", "sets without a box: neumann or dirichlet, "
                         "as for lattices"),
        "surface_criterion": (C.string, "divergence", "with dirichlet: divergence or kernel-sum (as for lattices), "
                              "or the name of a field of the file that flags surface particles (non-zero)"),
        "surface_threshold": (C.number(0, lo_open=True), None, "as for lattices (not used with a field)"),
        "walls": (dict, None, "walls on faces of box, which is then not periodic (its walled faces are walls, the "
                  "others free surfaces, as for lattices): mirror needs the box; extrapolated needs its wall "
                  "particles, one of walls.array, walls.field, walls.path (a box is optional: it names the faces "
                  "they stand for); see particles.walls and docs/walls.md"),
    },
    "particles/matrix": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, ""),
        "path": (C.string, REQUIRED, "the matrix an ISPH code solves: PETSc binary (MatView) or Matrix Market "
                 "(.mtx, coordinate or array, real/integer/pattern, general/symmetric/skew-symmetric), N x N; relative "
                 "to the case file (docs/user-matrix.md)"),
        "format": (C.choice(*MATRIX_FORMATS), "auto", "auto (from the file's first bytes), petsc or matrix-market"),
        "positions": (C.string, None, "a CSV (header x, y[, z]) or text table of one position per matrix row, for the "
                      "results file (and the modes for ParaView); relative to the case file"),
        "null_space": (C.choice(*NULL_SPACE_MODES), "auto", "auto: the constant when every row sums to 0, one "
                       "indicator per connected component; constant; none (non-singular); file: null_space_file"),
        "null_space_file": (C.string, None, "right null vectors (a PETSc binary Vec file, or a text table of N rows): "
                            "checked, ‖A z‖ ≤ 1e-10 ‖A‖ ‖z‖"),
        "spacing": (C.number(0, lo_open=True), 1.0, "δr of the results file's units (the matrix is used as it is)"),
    },
    "particles/taylor-green": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, ""),
        "dim": (C.integer(2, 2), 2, "2 (the Taylor–Green field is 2-D)"),
        "n": (C.integer(4), REQUIRED, "n × n lattice at t = 0, box L = n δr"),
        "spacing": (C.number(0, lo_open=True), 1.0, "δr; particle volume V = δr^2 (the flow keeps areas)"),
        "time": (C.number(0.0, 100.0), 1.0, "t in units of L/U: the lattice carried by u = U sin(kx) cos(ky), "
                 "v = −U cos(kx) sin(ky), k = 2π/L"),
        "reynolds": (C.number(0, lo_open=True), None, "Re = UL/ν of the decaying field (× e^(−2νk²t)); none: "
                     "inviscid, steady"),
        "steps": (C.integer(1), None, "fixed RK4 steps; none: 1000 per unit of (inviscid) time, at least 100; the "
                  "error is estimated by step doubling"),
    },
    "particles/shifted": {
        "kind": (C.choice(*PARTICLE_KINDS), REQUIRED, ""),
        "dim": (C.integer(2, 3), REQUIRED, "2 or 3"),
        "n": (C.integer(4), REQUIRED, "cells per direction of the periodic start lattice (N = n^d); more than "
              "twice the shifting kernel's support in δr (5.2 by default)"),
        "spacing": (C.number(0, lo_open=True), 1.0, "δr; particle volume V = δr^d"),
        "jitter": (C.number(0.0, 0.5, hi_open=True), 0.25, "start: the lattice jittered within jitter·δr"),
        "seed": (C.integer(0), 0, "seed of the starting jitter"),
        "iterations": (C.integer(0, 100000), 50, "Fickian shifting steps δr_a = −D ∇C_a, C_a = Σ_b V_b W_ab (Lind "
                       "et al. 2012), periodic"),
        "coefficient": (C.number(0, 1, lo_open=True), 0.1, "A in D = A h²"),
        "shift_kernel": (C.choice(*KERNEL_NAMES), "wendland-c2", "the kernel of the concentration C"),
        "shift_h_over_dr": (C.number(0, 5, lo_open=True), 1.3, "h/δr of the shifting kernel"),
        "max_shift": (C.number(0, 0.5, lo_open=True), 0.2, "each step's shift capped at max_shift·δr"),
    },
    "kernel": {
        "name": (C.choice(*KERNEL_NAMES), "wendland-c2", "wendland-c2, wendland-c4, wendland-c6 (support 2h), "
                 "cubic-spline (2h), quintic-spline (3h), gaussian (exp(−r²/h²), cut at 3h in the matrix, where "
                 "w/w(0) = e⁻⁹; σ and F∞ are the untruncated kernel's)"),
        "h_over_dr": (C.number(0, 20, lo_open=True), 2.0, "h/δr"),
    },
    "solve": {
        "extremes": (C.boolean, True, "λ_min (constant mode removed), λ_max and κ"),
        "spectrum": (C.choice(*SPECTRUM_MODES), "none", f"full: all N eigenvalues by dense LAPACK (N ≤ "
                     f"{FULL_SPECTRUM_MAX}); density: the kernel polynomial method"),
        "tol": (C.number(1e-15, 1e-2), 1.0e-10, "the relative error wanted of λ_min and λ_max (so about 2 tol of "
                "κ); each value is stored and printed with its error estimate. Where double precision cannot "
                "deliver it (λ_min of very large κ: the floor is about 256 ε κ), the run says so and stores "
                "LIMITED_BY_ROUNDING"),
        "constant_mode": (C.choice(*CONSTANT_MODES), "deflate", "deflate the constant vector, or pin particle 0's "
                          "pressure (the paper's alternative: the (N−1)×(N−1) matrix)"),
        "lambda_min_method": (C.choice(*LAMBDA_MIN_METHODS), "auto", "λ_min eigensolver: krylovschur; davidson-hypre "
                              "(the project's Davidson, one BoomerAMG V-cycle a step); davidson-gamg (the same with "
                              "GAMG); gd-hypre, gd-gamg (SLEPc's generalised Davidson with the same preconditioners); "
                              "lanczos (perfect lattices only); auto: davidson-hypre when κ estimated by Eq. (36) "
                              f"exceeds {DAVIDSON_ABOVE_KAPPA[2]:g} (1-D, 2-D) or {DAVIDSON_ABOVE_KAPPA[3]:g} (3-D), "
                              "krylovschur below (docs/solvers.md §3, §5)"),
        "lambda_max_method": (C.choice(*LAMBDA_MAX_METHODS), "auto", "λ_max eigensolver: lanczos (unrestarted, stopped "
                              "on the error estimate of its Ritz value) or krylovschur; auto: lanczos on perfect "
                              "periodic lattices, on perfect free-surface lattices in 2-D and 3-D except hexagonal "
                              "ones, and on lattices jittered by ≥ 0.1 δr; krylovschur elsewhere (docs/solvers.md §3, "
                              "§5)"),
        "max_steps": (C.integer(10), 100000, "most matrix-vector products of the Lanczos run (more is an error, "
                      "exit 1)"),
        "lambda_min_nev": (C.integer(0, 64), 0, "eigenvalues the λ_min solve converges; 0: 2d + 1 (the 2d-fold "
                           "lowest shell of a periodic box and one past it, whose distance is the gap of the error "
                           "estimate) for the Davidson solves started from the box's lowest modes and on perfect "
                           "periodic lattices, 2 for Krylov–Schur elsewhere (docs/solvers.md §1)"),
        "lambda_max_nev": (C.integer(0, 64), 0, "eigenvalues the SLEPc λ_max solve converges, for the gap of its "
                           "error estimate; 0: 2d + 1 on perfect periodic lattices, else 3"),
        "lambda_min_ncv": (C.integer(0), 0, "search space of the λ_min solve; 0: "
                           f"{LAMBDA_MIN_NCV['krylovschur']} for Krylov–Schur, {LAMBDA_MIN_NCV['davidson-hypre']} "
                           "for the Davidson methods, and every solve at least 2 nev + 2 (so 16 in 3-D)"),
        "lambda_max_ncv": (C.integer(16), 40, "Krylov subspace size of the λ_max solve"),
        "lambda_min_pc_moment": (C.number(0, 1, lo_open=True), 0.7,
                                 "the share of −L's long-wave moment that P_ρ keeps, the matrix of the pairs within ρ "
                                 "that the Davidson methods build their multigrid from (its diagonal lumped, so "
                                 "0 ≤ P_ρ ≤ −L; the eigenvalues stay −L's); 1: −L itself (docs/solvers.md §3)"),
        "density": (dict, {}, "spectral-density settings"),
        "preconditioners": (C.names(*PRECONDITIONERS), (), "none, jacobi, sor (symmetric SOR, ω = 1), icc (ICC(0)), "
                            "gamg, hypre (BoomerAMG), asm (additive Schwarz, overlap 1, ICC(0) inside): for each, the "
                            "spectrum and κ of M⁻¹(−L) and a CG pressure Poisson solve; empty: the stage is skipped"),
        "ppe": (dict, {}, "the pressure Poisson solve of the preconditioner study"),
    },
    "solve/density": {
        "moments": (C.integer(10, 100000), 200, "Chebyshev moments"),
        "vectors": (C.integer(1, 10000), 20, "random probe vectors"),
        "points": (C.integer(10, 100000), 400, "points of the density curve"),
        "seed": (C.integer(0), 0, "seed of the probe vectors"),
    },
    "solve/ppe": {
        "rhs": (C.string, "random", "right-hand side b of the CG solve (projected off the null space): random "
                "(standard normal, drawn by global index: the same on any number of ranks), or the name of a point "
                "field of the particle file (kind: file, e.g. the velocity divergence an ISPH code would use)"),
        "seed": (C.integer(0), 0, "seed of the random right-hand side (also of the CG-Lanczos estimate's, which is "
                 "always random)"),
        "rtol": (C.number(1e-14, 1e-1), 1.0e-8, "relative residual ‖b − A p‖/‖b‖ the CG solve stops at"),
    },
    "output": {
        "file": (C.string, None, "results file; none: results/NAME.h5; relative to the working directory; "
                 "--output FILE overrides it"),
        "eigenvectors": (C.boolean, False, "store the extreme eigenvectors in the results file, and write "
                         "STEM-modes.vtu beside it (a VTU file, the modes as point data) for ParaView"),
        "plots": (C.boolean, True, "PNG plots beside the results file"),
        "report": (C.boolean, True, "a Markdown report NAME.md beside the results file: the particle set, λ_min, "
                   "λ_max and κ beside the theory, the distinct eigenvalues with multiplicities (lattices), the "
                   "solver statistics, the plots linked"),
    },
}


def _section(path: str, where: str, data, schema: dict) -> dict:
    if not isinstance(data, dict):
        raise CaseError(f"{path}: {where or 'top level'}: must be a mapping of keys")
    out = {}
    for key in data:
        if key not in schema:
            close = difflib.get_close_matches(str(key), list(schema), n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            raise CaseError(
                f"{path}: {_key(where, key)}: unknown key{hint} (allowed: {', '.join(schema)})"
            )
    for key, (check, default, _) in schema.items():
        if key not in data or data[key] is None:
            if default is REQUIRED:
                raise CaseError(f"{path}: {_key(where, key)}: missing (required)")
            out[key] = default
            continue
        value = data[key]
        if check is dict:
            if not isinstance(value, dict):
                raise CaseError(f"{path}: {_key(where, key)}: must be a mapping of keys")
            out[key] = value
            continue
        try:
            out[key] = check(value)
        except ValueError as exc:
            raise CaseError(f"{path}: {_key(where, key)}: {exc} (got {value!r})") from None
    return out


def _key(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def load_case(path: str, output_override: str | None = None, snapshot: str | None = None) -> Case:
    """Read and validate a case file; raises CaseError with a one-line message.  ``snapshot``:
    the one file of a series (``series_snapshots``) to take as ``particles.path`` (kind: file);
    without it a ``particles.path`` naming a sequence is refused (``series`` runs those)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise CaseError(f"{path}: cannot read the case file ({exc.strerror})") from None
    try:
        raw = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CaseError(f"{path}: not valid YAML{where}") from None
    return case_from_mapping(raw if raw is not None else {}, path, text, output_override, snapshot=snapshot)


def case_from_mapping(raw: dict, path: str = "<python>", text: str | None = None,
                      output_override: str | None = None, arrays=None, snapshot: str | None = None) -> Case:
    """The ``Case`` of a case file's contents ``raw`` (the YAML as a dict), validated as
    ``load_case`` validates a file (``path`` names it in the messages; ``text``, the case as
    written, defaults to ``raw`` as YAML; ``snapshot`` as for ``load_case``).  ``arrays``
    (``particles.arrays.raw_from_arrays``) stands for the file of a ``kind: file`` set given as
    NumPy arrays (the Python API)."""
    if text is None:
        text = yaml.safe_dump(raw, sort_keys=False)
    top = _section(path, "", raw, SCHEMA[""])
    particles_raw = top["particles"]
    kind = _section(path, "particles", {"kind": particles_raw.get("kind")}, SCHEMA["particles"])["kind"]
    p = _section(path, "particles", particles_raw, SCHEMA[f"particles/{kind}"])
    kernel = KernelSpec(**_section(path, "kernel", top["kernel"], SCHEMA["kernel"]))
    solve = _section(path, "solve", top["solve"], SCHEMA["solve"])
    solve["density"] = DensitySpec(**_section(path, "solve.density", solve["density"], SCHEMA["solve/density"]))
    solve["ppe"] = PPESpec(**_section(path, "solve.ppe", solve["ppe"], SCHEMA["solve/ppe"]))
    solve = SolveSpec(**solve)
    output = _section(path, "output", top["output"], SCHEMA["output"])
    name = top["name"] or os.path.splitext(os.path.basename(path))[0]

    if kind == "lattice":
        walls = _walls(path, p)
        try:
            particles = Lattice(
                dim=p["dim"], n=p["n"], spacing=p["spacing"], periodic=p["periodic"],
                packing=p["packing"], jitter=p["jitter"], seed=p["seed"], **walls,
            )
        except ValueError as exc:
            raise CaseError(f"{path}: particles.packing: {exc}") from None
        if walls.get("wall_model") == "unknowns":
            particles = _with_wall_unknowns(particles, kernel)
    elif kind == "file":
        file_path = p["path"]
        if not os.path.isabs(file_path):
            file_path = os.path.join(os.path.dirname(os.path.abspath(path)), file_path)
        if arrays is None:
            file_path = _one_snapshot(path, p["path"], file_path, snapshot)
        if p["box"] is not None and len(p["box"]) != p["dim"]:
            raise CaseError(f"{path}: particles.box: needs {p['dim']} lengths, one per dimension (got {len(p['box'])})")
        if p["axes"] != "auto" and len(p["axes"]) != p["dim"]:
            raise CaseError(f"{path}: particles.axes: needs {p['dim']} names of x, y, z, one per dimension (dim: "
                            f"{p['dim']}), or auto (got [{', '.join(p['axes'])}])")
        given = dict(volume_source=p["volumes"], array=p["array"], file_format=p["format"], outside=p["outside_box"],
                     walls=_file_walls(path, p, particles_raw), axes=p["axes"], check_h=p["file_h"] == "check")
        if arrays is not None:
            particles = ArrayParticles(ARRAYS_PATH, p["dim"], p["spacing"], p["box"], **given, raw=arrays)
        else:
            particles = FileParticles(file_path, p["dim"], p["spacing"], p["box"], **given)
        if arrays is None and not os.path.isfile(file_path):
            raise CaseError(f"{path}: particles.path: no such file {file_path}")
        if particles.walls is not None and particles.walls.model == "unknowns":
            particles = FluidAndWalls(particles)  # the file's wall particles, read by check_particles
    elif kind == "matrix":
        here = os.path.dirname(os.path.abspath(path))
        relative = (lambda f: f if f is None or os.path.isabs(f) else os.path.join(here, f))  # noqa: E731
        for key in ("path", "positions", "null_space_file"):
            if p[key] is not None and not os.path.isfile(relative(p[key])):
                raise CaseError(f"{path}: particles.{key}: no such file {relative(p[key])}")
        if (p["null_space"] == "file") != (p["null_space_file"] is not None):
            raise CaseError(f"{path}: particles.null_space_file: goes with null_space: file (and it needs one)")
        particles = MatrixParticles(relative(p["path"]), p["format"], relative(p["positions"]), p["null_space"],
                                    relative(p["null_space_file"]), p["spacing"])
    elif kind == "taylor-green":
        particles = TaylorGreenParticles(
            n=p["n"], spacing=p["spacing"], time=p["time"], reynolds=p["reynolds"], steps=p["steps"],
        )
    else:
        try:
            particles = ShiftedParticles(
                dim=p["dim"], n=p["n"], spacing=p["spacing"], jitter=p["jitter"], seed=p["seed"],
                iterations=p["iterations"], coefficient=p["coefficient"], shift_kernel=p["shift_kernel"],
                shift_h_over_dr=p["shift_h_over_dr"], max_shift=p["max_shift"],
            )
        except ValueError as exc:
            raise CaseError(f"{path}: particles.n: {exc}") from None

    surface = SurfaceSpec()
    if "free_surface" in p:
        surface = SurfaceSpec(p["free_surface"], p["surface_criterion"], p["surface_threshold"])
        if surface.dirichlet and particles.periodic:
            raise CaseError(f"{path}: particles.free_surface: dirichlet needs a set with a free surface "
                            "(periodic: false, or a file without a box)")
        if surface.dirichlet and solve.constant_mode == "pin":
            raise CaseError(f"{path}: solve.constant_mode: pin is for the constant mode, which "
                            "free_surface: dirichlet removes (use deflate)")
        if surface.threshold is not None and surface.by_field:
            raise CaseError(f"{path}: particles.surface_threshold: not used with the field {surface.criterion} "
                            f"(a threshold goes with {' or '.join(SURFACE_CRITERIA)})")

    if solve.spectrum == "full" and kind != "file" and particles.n_particles > FULL_SPECTRUM_MAX:
        raise CaseError(
            f"{path}: solve.spectrum: full needs N ≤ {FULL_SPECTRUM_MAX} (N = {particles.n_particles}); use density"
        )
    if solve.preconditioners and solve.ppe.rhs != "random" and kind != "file":
        raise CaseError(f"{path}: solve.ppe.rhs: a field ({solve.ppe.rhs!r}) needs a particle file (kind: file); "
                        "other sets take random")
    if particles.walls is not None and particles.walls.model == "extrapolated":
        check_nonsymmetric(path, solve)
    theory_answers = (top["theory"] == "auto" and particles.has_exact_theory and solve.constant_mode == "deflate"
                      and not surface.dirichlet)
    if not solve.extremes and solve.spectrum == "none" and not theory_answers:
        raise CaseError(f"{path}: solve: nothing to compute (set extremes: true or spectrum: full|density; "
                        "only a perfect periodic lattice, or a cubic one closed by mirror walls, with theory: auto "
                        "is answered by the theory alone)")

    out_file = output_override or output["file"] or os.path.join("results", f"{name}.h5")
    output = OutputSpec(file=out_file, eigenvectors=output["eigenvectors"], plots=output["plots"], report=output["report"])
    return Case(
        path=path, text=text, name=name, particles=particles,
        kernel=kernel, solve=solve, theory=top["theory"], output=output, surface=surface,
    )


def _one_snapshot(path: str, given: str, file_path: str, snapshot: str | None) -> str:
    """The particle file of a run: ``snapshot`` (one file of a series), else ``file_path``,
    refused when it names a sequence (a glob or a folder: the ``series`` command runs those)."""
    if snapshot is not None:
        return os.path.abspath(snapshot)
    if is_sequence(file_path):
        count = len(matching_files(file_path)[0])
        matches = f"matches {count} file{'s' if count != 1 else ''}" if count else "matches no particle file"
        raise CaseError(f"{path}: particles.path: {given} {matches} (a sequence of snapshots): a run takes one "
                        f"file; python -m sph_slepc series {path} runs them one after another")
    return file_path


def series_snapshots(path: str) -> Snapshots:
    """The snapshot files of a series case, in order (``particles/sequences.py``): its
    ``particles.path`` (kind: file) a file, a glob or a folder, relative to the case file.
    CaseError (one line naming particles.path) when none matches, formats are mixed, ...; a case
    that is bad otherwise gets ``load_case``'s own error."""
    from .particles import ParticleFileError

    try:
        with open(path, encoding="utf-8") as fh:
            raw = yaml.load(fh.read(), Loader=_Loader)
    except (OSError, yaml.YAMLError):
        raw = None
    p = raw.get("particles") if isinstance(raw, dict) else None
    if not isinstance(p, dict) or p.get("kind") != "file" or not isinstance(p.get("path"), str) or not p["path"]:
        if not isinstance(p, dict) or p.get("kind") == "file":
            load_case(path)  # its own one-line error (unreadable, not YAML, particles.path missing)
        raise CaseError(f"{path}: particles.kind: a series needs kind: file, particles.path naming its snapshot "
                        f"files (a glob, a folder or one file) (got {p.get('kind')!r})")
    given = p["path"]
    where = given if os.path.isabs(given) else os.path.join(os.path.dirname(os.path.abspath(path)), given)
    try:
        return find_snapshots(where, given)
    except ParticleFileError as exc:
        raise CaseError(f"{path}: particles.path: {exc}") from None


def check_nonsymmetric(path: str, solve: SolveSpec) -> None:
    """What a non-symmetric operator (extrapolated walls, a user's matrix) cannot be asked for,
    one line each (a matrix's is known once it is read: the pipeline calls this then)."""
    if not solve.extremes:
        raise CaseError(f"{path}: solve.extremes: a non-symmetric operator (walls: extrapolated) needs extremes: "
                        "true (its left null space and singular values come with them)")
    if solve.spectrum == "density":
        raise CaseError(f"{path}: solve.spectrum: density (the kernel polynomial method) needs a symmetric operator "
                        "(walls: extrapolated is not): none or full")
    for key in ("lambda_min_method", "lambda_max_method"):
        if getattr(solve, key) != "auto":
            raise CaseError(f"{path}: solve.{key}: a non-symmetric operator (walls: extrapolated) has its own method "
                            "(non-Hermitian Krylov–Schur and SVD): auto")
    if "icc" in solve.preconditioners:
        raise CaseError(f"{path}: solve.preconditioners: icc needs a symmetric operator (walls: extrapolated is not): "
                        "none, jacobi, sor, gamg, hypre or asm")


def _walls(path: str, p: dict) -> dict:
    """The ``Lattice`` arguments of ``particles.walls`` (none without it), checked."""
    if p.get("walls") is None:
        return {}
    w = _section(path, "particles.walls", p["walls"], SCHEMA["particles/walls"])
    if p["periodic"]:
        raise CaseError(f"{path}: particles.walls: a periodic side cannot have a wall (walls need periodic: false: "
                        "the fluid on the cell centres, the walls on the box's faces)")
    faces = WALL_SIDES[: 2 * p["dim"]]
    sides = w["sides"] if w["sides"] is not None else faces
    outside = [s for s in sides if s not in faces]
    if outside:
        raise CaseError(f"{path}: particles.walls.sides: {outside[0]} is not a face of a {p['dim']}-D box "
                        f"(faces: {', '.join(faces)})")
    if not sides:
        raise CaseError(f"{path}: particles.walls.sides: empty (leave walls out for a free surface)")
    if w["layers"] and w["model"] == "mirror":
        raise CaseError(f"{path}: particles.walls.layers: mirror walls have no wall particles (layers are for "
                        "model: extrapolated or unknowns)")
    _no_file_wall_keys(path, w)
    return {"wall_model": w["model"], "wall_sides": tuple(s for s in faces if s in sides), "wall_layers": w["layers"]}


def _no_file_wall_keys(path: str, w: dict) -> None:
    """A lattice's wall particles are the lattice continued: the keys of a file's are not for it."""
    for key in WALL_SOURCES + ("values",):
        if w[key] is not None:
            raise CaseError(f"{path}: particles.walls.{key}: names a file's wall particles (kind: file); a "
                            "lattice's are the lattice continued across the walls (layers)")


def _file_walls(path: str, p: dict, given: dict):
    """The ``FileWalls`` of ``particles.walls`` of a file (None without it), checked: mirror walls
    need the box and no wall particles; extrapolated walls exactly one source of wall particles
    (array, field, path), the box optional; with walls the box is not periodic."""
    if p.get("walls") is None:
        return None
    w = _section(path, "particles.walls", p["walls"], SCHEMA["particles/walls"])
    where = f"{path}: particles.walls"
    sources = [key for key in WALL_SOURCES if w[key] is not None]
    if w["layers"]:
        raise CaseError(f"{where}.layers: a file's wall particles are its own (layers continue a lattice); "
                        "leave it out")
    if given.get("outside_box") is not None:
        raise CaseError(f"{path}: particles.outside_box: wraps particles into a periodic box, and a box with walls "
                        "has no periodic side (its walled faces are walls, the others free surfaces); leave it out")
    if w["values"] is not None and w["field"] is None:
        raise CaseError(f"{where}.values: go with walls.field (the values of that field that flag wall particles)")
    if w["model"] == "mirror":
        if sources:
            raise CaseError(f"{where}.{sources[0]}: mirror walls have no wall particles (the images are the fluid's "
                            "own, across the faces of particles.box); array, field and path are for model: "
                            "extrapolated or unknowns")
        if p["box"] is None:
            raise CaseError(f"{path}: particles.box: mirror walls need the box whose faces they are (side lengths, "
                            "origin 0)")
    else:
        if sources == ["array", "path"]:
            sources = ["path"]  # the array of the second file
        if len(sources) != 1:
            given_text = f"{' and '.join(sources)} given" if sources else "none given"
            raise CaseError(f"{where}: {w['model']} walls on a file need their wall particles from exactly one of "
                            f"array (a PySPH array), field (with values) or path (a second file) ({given_text})")
        if w["sides"] is not None and p["box"] is None:
            raise CaseError(f"{where}.sides: name faces of particles.box, and there is none (give the box, or leave "
                            "sides out)")
    lengths = () if p["box"] is None else p["box"]
    faces = WALL_SIDES[: 2 * p["dim"]] if lengths else ()
    sides = w["sides"] if w["sides"] is not None else faces
    outside = [s for s in sides if s not in faces]
    if outside:
        raise CaseError(f"{where}.sides: {outside[0]} is not a face of a {p['dim']}-D box (faces: {', '.join(faces)})")
    if lengths and not sides:
        raise CaseError(f"{where}.sides: empty (leave walls out for a free surface)")
    source = sources[0] if w["model"] != "mirror" else ""
    name = {"array": w["array"], "field": w["field"], "path": w["path"], "": ""}[source]
    if source == "path":
        name = name if os.path.isabs(name) else os.path.join(os.path.dirname(os.path.abspath(path)), name)
        if not os.path.isfile(name):
            raise CaseError(f"{where}.path: no such file {name}")
    return FileWalls(w["model"], tuple(s for s in faces if s in sides), tuple(lengths), 0, source, name,
                     w["values"] or (), w["array"] if source == "path" else None)


def _with_wall_unknowns(lattice: Lattice, kernel: KernelSpec) -> FluidAndWalls:
    """A lattice with ``unknowns`` walls as the set of its fluid and wall particles: the lattice's
    ``wall_particles``, ``layers`` of them (0: as many as the kernel's support needs,
    ``operator.walls.wall_layers``), recorded in its walls."""
    support = make_kernel(kernel.name, max(lattice.dim, 1), kernel.h_over_dr, lattice.spacing)
    layers = wall_layers(lattice.walls, support, lattice.spacing)
    lattice = dataclasses.replace(lattice, wall_layers=layers)
    return FluidAndWalls(lattice, lattice.wall_particles(layers))


def check_output_writable(case: Case) -> None:
    """Create the output folder if needed and make sure a file can be written there."""
    folder = os.path.dirname(os.path.abspath(case.output.file))
    key = "output.file"
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise CaseError(f"{case.path}: {key}: cannot create folder {folder} ({exc.strerror})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CaseError(f"{case.path}: {key}: folder {folder} is not writable")
    if os.path.isdir(case.output.file):
        raise CaseError(f"{case.path}: {key}: {case.output.file} is a folder, not a file")


def _check_file(case: Case, particles: FileParticles) -> None:
    """Read the particle file now: a bad one is a one-line CaseError naming its key; so is a
    PySPH file whose h array is not the case's h (``_check_smoothing_length``)."""
    from .particles import ParticleFileError

    try:
        particles.check()
    except ParticleFileError as exc:
        raise CaseError(f"{case.path}: particles.{exc.key}: {exc}") from None
    _check_smoothing_length(case, particles)


#: A PySPH file's h agrees with the case's h = (h/δr) δr when within this relative difference.
H_AGREEMENT = 1e-6


def _check_smoothing_length(case: Case, particles: FileParticles) -> None:
    """A PySPH file's ``h`` array (its fluid's) must be the case's h = kernel.h_over_dr ×
    particles.spacing, on every particle within ``H_AGREEMENT``: the operator takes one h."""
    h = particles.smoothing_lengths()
    if h is None or len(h) == 0 or not particles.check_h:
        return
    wanted = case.kernel.h_over_dr * particles.spacing
    if np.all(np.abs(h - wanted) <= H_AGREEMENT * wanted):
        return
    name, dr = particles.path, particles.spacing
    if np.ptp(h) > H_AGREEMENT * np.abs(h).max():
        raise CaseError(f"{case.path}: kernel.h_over_dr: {name} has a variable h (from {h.min():.6g} to "
                        f"{h.max():.6g}), and the operator takes one h (here {case.kernel.h_over_dr:g} × δr = "
                        f"{wanted:.6g}); a file of constant h, please")
    hf = float(np.median(h))
    raise CaseError(f"{case.path}: kernel.h_over_dr: {case.kernel.h_over_dr:g} gives h = {wanted:.6g} with "
                    f"particles.spacing {dr:g}, and {name} has h = {hf:.6g} (h/δr = {hf / dr:.6g} for this "
                    "spacing): set h_over_dr to it, or the spacing")


def check_particles(case: Case) -> None:
    """Read a particle file (or a matrix file's header) now, so that a bad one fails before any
    heavy work."""
    if isinstance(case.particles, MatrixParticles):
        from .particles import ParticleFileError

        try:
            case.particles.check()
        except ParticleFileError as exc:
            raise CaseError(f"{case.path}: particles.{getattr(exc, 'key', 'path')}: {exc}") from None
        if case.output.eigenvectors and case.particles.positions_path is None:
            raise CaseError(f"{case.path}: output.eigenvectors: the modes of a matrix need particles.positions")
        if case.solve.constant_mode == "pin":
            raise CaseError(f"{case.path}: solve.constant_mode: a matrix's null space is found (particles.null_space), "
                            "not pinned: deflate")
    if isinstance(case.particles, FluidAndWalls) and isinstance(case.particles.fluid, FileParticles):
        _check_file(case, case.particles.fluid)
        by_field = {"particles.surface_criterion": case.surface.dirichlet and case.surface.by_field,
                    "solve.ppe.rhs": bool(case.solve.preconditioners) and case.solve.ppe.rhs != "random"}
        for key in (k for k, named in by_field.items() if named):
            raise CaseError(f"{case.path}: {key}: names a field of the file, and with walls: {{model: unknowns}} the "
                            "wall particles carry unknowns too, with no value of it defined; use a criterion "
                            f"({', '.join(SURFACE_CRITERIA)}) or rhs: random, or walls: {{model: extrapolated}}")
        try:
            n = case.particles.n_particles
        except ValueError as exc:
            raise CaseError(f"{case.path}: particles.walls: {exc}") from None
        if case.solve.spectrum == "full" and n > FULL_SPECTRUM_MAX:
            raise CaseError(f"{case.path}: solve.spectrum: full needs N ≤ {FULL_SPECTRUM_MAX} (N = {n}, fluid and "
                            "wall particles); use density")
    if isinstance(case.particles, FileParticles):
        from .particles import ParticleFileError

        _check_file(case, case.particles)
        if not PER_PARTICLE_VOLUMES_ASSEMBLED and case.particles.uniform_volume is None:
            v = case.particles.volumes(np.arange(case.particles.n_particles))
            raise CaseError(
                f"{case.path}: particles.volumes: {case.particles.volume_source} gives volumes from {v.min():.6g} "
                f"to {v.max():.6g}, and this version assembles -L with one volume for all particles (use uniform)"
            )
        if case.surface.dirichlet and case.surface.by_field:
            try:
                case.particles.point_field(case.surface.criterion, "surface_criterion", "the free surface")
            except ParticleFileError as exc:
                raise CaseError(f"{case.path}: particles.{exc.key}: {exc} (or: {', '.join(SURFACE_CRITERIA)})") from None
        if case.solve.preconditioners and case.solve.ppe.rhs != "random":
            try:
                case.particles.point_field(case.solve.ppe.rhs, "ppe.rhs", "the PPE's right-hand side")
            except ParticleFileError as exc:
                raise CaseError(f"{case.path}: solve.ppe.rhs: {exc}") from None
        n = case.particles.n_particles
        if case.solve.spectrum == "full" and n > FULL_SPECTRUM_MAX:
            raise CaseError(f"{case.path}: solve.spectrum: full needs N ≤ {FULL_SPECTRUM_MAX} (N = {n}); use density")


# -- the reference of the case file, rendered from SCHEMA (docs/case-file.md) ----------------

_REFERENCE_HEADER = """\
# The case file

<!-- Generated from SCHEMA in src/sph_slepc/config.py by `python docs/make_case_file.py`;
     do not edit by hand: change SCHEMA and run the script again. -->

A case file is YAML. Every key, its type and range, its default and its meaning are defined
in one place, `SCHEMA` in `src/sph_slepc/config.py`; this page is generated from it, so it
says what the checker accepts.

- **Unknown keys are errors**, and so is every value out of range: the run stops before any
  work with one line on stderr, `FILE: KEY: what is wrong (what is allowed) (got VALUE)`, and
  exit status 2. A key left out, or given an empty value, takes its default.
- **Paths**: `particles.path` is relative to the case file's folder (an absolute path is kept);
  `output.file` is relative to the working directory, and `--output FILE` on the command line
  overrides it.
- **Numbers as people write them**: `1e-10`, `.5`, `-2e+3` and `5.e-3` are floats (plain YAML
  1.1 would read `1e-10` as a string), and exponent notation of a whole number (`1E6`,
  `2.5e3`) is an integer, so every numeric key, integer keys included, takes them. A bare
  `off` (YAML's false) is read as `off` for `theory`.
- **Rules across keys**: `free_surface: dirichlet` needs a set with a free surface
  (`periodic: false`, or a file without a `box`) and `constant_mode: deflate`;
  `surface_threshold` goes with `divergence` or `kernel-sum`, not with a field;
  `spectrum: full` needs N ≤ {full_max}; `solve.ppe.rhs` other than `random` needs
  `kind: file`; a box has one length per dimension; `extremes: false` needs a `spectrum`.
- **Defaults**: "none" is an absent value whose meaning the last column gives; "required" must
  be given; a default of 0 for `solve.*_nev` and `solve.lambda_min_ncv` means the policy the
  last column states (measured in docs/solvers.md).

An example, `cases/cartesian-2d-n10.yaml` (the paper's 10 × 10 lattice):

```yaml
name: cartesian-2d-n10
particles:
  kind: lattice
  dim: 2
  n: 10
  spacing: 1.0
  periodic: true
  jitter: 0.0
  seed: 0
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/cartesian-2d-n10.h5
  eigenvectors: false
  plots: true
```
"""

_SECTION_TITLES = {
    "": "Top level",
    "particles": "`particles`",
    "particles/lattice": "`particles` with `kind: lattice`",
    "particles/walls": "`particles.walls` (lattices with `periodic: false`, and files)",
    "particles/file": "`particles` with `kind: file`",
    "particles/matrix": "`particles` with `kind: matrix`",
    "particles/taylor-green": "`particles` with `kind: taylor-green`",
    "particles/shifted": "`particles` with `kind: shifted`",
    "kernel": "`kernel`",
    "solve": "`solve`",
    "solve/density": "`solve.density` (with `spectrum: density`)",
    "solve/ppe": "`solve.ppe` (with `preconditioners`)",
    "output": "`output`",
}


def _allowed(check) -> str:
    """What a key takes, as its checker states it (the message it gives for a bad value)."""
    if check is dict:
        return "a mapping (its section below)"
    try:
        check(object())
    except ValueError as exc:
        text = str(exc)
        return text[len("must be "):] if text.startswith("must be ") else text
    return "anything"


def _default_text(default) -> str:
    if default is REQUIRED:
        return "required"
    if default is None:
        return "none"
    if isinstance(default, bool):
        return f"`{str(default).lower()}`"
    if isinstance(default, dict):
        return "—"
    if isinstance(default, tuple):
        return "`[]`" if not default else f"`[{', '.join(map(str, default))}]`"
    return f"`{default}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def case_file_reference() -> str:
    """The Markdown reference of the case file (``docs/case-file.md``): a header on paths,
    numbers and rules across keys, then one table per section of ``SCHEMA`` (key, what it takes
    as its checker states it, default, meaning)."""
    out = [_REFERENCE_HEADER.format(full_max=FULL_SPECTRUM_MAX)]
    for section, keys in SCHEMA.items():
        prefix = ("particles.walls" if section == "particles/walls" else
                  "particles" if section.startswith("particles/") else section).replace("/", ".")
        rows = [
            (key, check, default, help_text) for key, (check, default, help_text) in keys.items()
            if not (section.startswith("particles/") and key == "kind")
        ]
        out.append(f"## {_SECTION_TITLES.get(section, section)}\n")
        out.append("| key | takes | default | meaning |")
        out.append("| --- | --- | --- | --- |")
        for key, check, default, help_text in rows:
            name = ".".join(filter(None, [prefix, key]))
            out.append(f"| `{name}` | {_cell(_allowed(check))} | {_cell(_default_text(default))} | {_cell(help_text)} |")
        out.append("")
    return "\n".join(out)
