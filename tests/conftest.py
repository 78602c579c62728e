"""Shared fixtures. The suite runs twice: ``pytest`` and ``mpiexec -n 2 python -m pytest``; a
test that builds distributed objects uses ``comm`` (COMM_WORLD) so it runs on every rank.

With ``SPH_SLEPC_REQUIRE_SOLVERS=1`` (``./run.sh test`` sets it) the session stops at once, with
a non-zero status, when petsc4py, slepc4py or mpi4py cannot be imported: otherwise the tests of
the solver stack skip and the run would pass without having run them."""
from __future__ import annotations

import importlib
import itertools
import math
import os

import numpy as np
import pytest
import yaml

from sph_slepc.operator.reference import dense_minus_laplacian  # noqa: F401  (the tests' reference)
from sph_slepc.operator.reference import periodic_shifts

SOLVER_MODULES = ("petsc4py", "slepc4py", "mpi4py")


def pytest_configure(config):
    if os.environ.get("SPH_SLEPC_REQUIRE_SOLVERS") != "1":
        return
    for name in SOLVER_MODULES:
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - any failure to import is the same failure here
            pytest.exit(f"SPH_SLEPC_REQUIRE_SOLVERS=1 but {name} cannot be imported "
                        f"({type(exc).__name__}: {exc}): the solver tests would skip", returncode=1)


@pytest.fixture(scope="session")
def comm():
    from mpi4py import MPI

    return MPI.COMM_WORLD


@pytest.fixture
def write_case(tmp_path):
    """write_case(dict) -> path of a YAML case file in a per-process temporary folder."""
    counter = itertools.count()

    def write(data: dict, name: str | None = None) -> str:
        path = tmp_path / (name or f"case{next(counter)}.yaml")
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return str(path)

    return write


def _kernel_of(case):
    from sph_slepc.kernels import make_kernel

    p = case.particles
    return make_kernel(case.kernel.name, p.dim, case.kernel.h_over_dr, p.spacing)


FACES = ("x-", "x+", "y-", "y+", "z-", "z+")  # written here, not taken from the package


def _copies(x: float, length: float, lower: bool, upper: bool, radius: float) -> list:
    """Every coordinate of x's images along one axis (x itself first) within ``radius`` of [0, L]."""
    out = [x]
    if lower and upper:
        m_max = int(np.ceil(radius / (2 * length))) + 1
        for m in range(-m_max, m_max + 1):
            for image in (x + 2 * m * length, -x + 2 * m * length):
                if image != x and -radius < image < length + radius:
                    out.append(image)
    elif lower and -x > -radius:
        out.append(-x)
    elif upper and 2 * length - x < length + radius:
        out.append(2 * length - x)
    return out


def dense_with_mirror_walls(kernel, x: np.ndarray, lengths, sides, volume) -> np.ndarray:
    """-L of the fluid at ``x`` with mirror images across the faces ``sides``: row a sums
    W(|r_a - r_b'|)(p_a - p_b) over every copy b' of every b (its own copies add nothing), with
    W = -2 V_b w'(r)/r (``volume``: one V, or one a particle, each image carrying its source's)."""
    n, d = x.shape
    radius = kernel.support_radius
    V = np.broadcast_to(np.asarray(volume, dtype=float), (n,))
    A = np.zeros((n, n))
    for b in range(n):
        for copy in mirror_copies(x[b], lengths, sides, radius):
            r = np.linalg.norm(x - copy, axis=1)
            inside = (r < radius) & (np.arange(n) != b)
            w = np.zeros(n)
            w[inside] = -2.0 * V[b] * kernel.dw_over_r(r[inside])
            A[:, b] -= w
            A[np.arange(n), np.arange(n)] += w
    return A




def mirror_copies(point, lengths, sides, radius: float) -> list:
    """``point`` and every mirror image of it across the faces ``sides`` within ``radius`` of the box."""
    per_axis = [_copies(point[j], lengths[j], FACES[2 * j] in sides, FACES[2 * j + 1] in sides, radius)
                for j in range(len(point))]
    return [np.asarray(c) for c in itertools.product(*per_axis)]


def wall_sites(n: int, dim: int, sides, layers: int, spacing: float = 1.0) -> np.ndarray:
    """The cubic lattice's sites (k + ½) δr, k in [−layers, n + layers) a direction, outside the
    box [0, n δr]^d only across the faces ``sides`` (written here, by loops)."""
    out = []
    for k in itertools.product(range(-layers, n + layers), repeat=dim):
        outside = [j for j in range(dim) if not 0 <= k[j] < n]
        if outside and all(FACES[2 * j] in sides if k[j] < 0 else FACES[2 * j + 1] in sides for j in outside):
            out.append([(kj + 0.5) * spacing for kj in k])
    return np.array(out).reshape(-1, dim)


def dense_with_extrapolated_walls(kernel, x: np.ndarray, walls: np.ndarray, volume,
                                  wall_volumes=None) -> np.ndarray:
    """-L of the fluid at ``x`` with dummy wall particles at ``walls`` whose pressure is the Shepard
    average of the fluid, p_w = Σ_f V_f w(r_wf) p_f / Σ_f V_f w(r_wf): row a is Σ_b W_ab (p_a − p_b)
    over the fluid plus Σ_w W_aw (p_a − p_w), W = −2 V w'(r)/r within the support (all pairs, by
    loops); ``volume``: one V for all, or the fluid's V_f (the wall particles' ``wall_volumes``)."""
    from sph_slepc.operator.reference import dense_symmetrised

    R = kernel.support_radius
    V = np.broadcast_to(np.asarray(volume, dtype=float), (len(x),))
    Vw = V[:1].repeat(len(walls)) if wall_volumes is None else np.asarray(wall_volumes, dtype=float)
    A = dense_minus_laplacian(kernel, x, volume, None) if np.ndim(volume) == 0 else dense_symmetrised(kernel, x, V)[0]
    for w, vw in zip(walls, Vw):
        r_f = np.linalg.norm(x - w, axis=1)
        near = r_f < R
        if not near.any():
            continue
        s = np.where(near, V * kernel.w(np.where(near, r_f, 0.0)), 0.0)
        s /= s.sum()
        for a in np.flatnonzero(near):
            W = -2.0 * vw * kernel.dw_over_r(r_f[a])
            A[a, a] += W
            A[a, :] -= W * s
    return A


def dense_all_pairs(kernel, x: np.ndarray, volumes: np.ndarray) -> np.ndarray:
    """-L of Eqs. (1)-(2) over every pair of the points ``x`` (no box, no image), written here:
    (-L p)_a = Σ_b W_ab (p_a − p_b), W_ab = −2 V_b w'(r_ab)/r_ab within the support."""
    x, v = np.asarray(x, dtype=float), np.asarray(volumes, dtype=float)
    d = x[:, None, :] - x[None, :, :]
    r = np.sqrt((d * d).sum(-1))
    inside = (r < kernel.support_radius) & (r > 0.0)
    W = np.zeros_like(r)
    W[inside] = -2.0 * kernel.dw_over_r(r[inside])
    W *= v[None, :]
    return np.diag(W.sum(1)) - W


def wall_unknowns_sites(case) -> tuple[np.ndarray, np.ndarray]:
    """(positions, is_wall) of a lattice case with wall particles as unknowns, the reference's order:
    the fluid (the lattice's own order), then ``wall_sites`` by loops, ceil(R/δr − ½) layers
    unless the case sets them."""
    p = case.particles
    fluid = p.fluid
    kernel = _kernel_of(case)
    asked = yaml.safe_load(case.text)["particles"]["walls"].get("layers") or 0
    layers = asked or int(math.ceil(kernel.support_radius / p.spacing - 0.5))
    x = fluid.positions(np.arange(fluid.n_particles))
    if hasattr(fluid, "path"):  # a file's own wall particles, as its reader gives them
        walls = fluid.wall_particles()
    else:
        walls = wall_sites(fluid.n, fluid.dim, p.walls.sides, layers, p.spacing)
    return np.concatenate([x, walls]), np.r_[np.zeros(len(x), bool), np.ones(len(walls), bool)]


def reference_order(case) -> np.ndarray:
    """For each global index of a case with wall unknowns, its index in ``wall_unknowns_sites``'
    order (matched by exact position)."""
    x, _ = wall_unknowns_sites(case)
    where = {tuple(row): i for i, row in enumerate(x)}
    return np.array([where[tuple(row)] for row in case.particles.positions(np.arange(case.particles.n_particles))])


def brute_force_case(case) -> np.ndarray:
    """The dense reference matrix of a validated case (with wall unknowns: in the order of
    ``wall_unknowns_sites``)."""
    p = case.particles
    if getattr(p, "is_matrix", False):  # a user's Matrix Market file, read by SciPy
        import scipy.io

        return np.asarray(scipy.io.mmread(p.path).todense())
    if p.walls is not None and p.walls.model == "unknowns":
        x, _ = wall_unknowns_sites(case)
        fluid = p.fluid
        if not hasattr(fluid, "path") or fluid.uniform_volume is not None:
            return dense_all_pairs(_kernel_of(case), x, np.full(len(x), p.spacing**p.dim))
        # a file's own volumes, the fluid's and the wall particles': V^½ (-L) V^-½, the matrix the run solves
        v = np.r_[fluid.volumes(np.arange(fluid.n_particles)), fluid.wall_volumes()]
        return np.sqrt(v)[:, None] * dense_all_pairs(_kernel_of(case), x, v) / np.sqrt(v)[None, :]
    x = p.positions(np.arange(p.n_particles))
    if p.walls is not None and hasattr(p, "path"):  # a file's walls, its particles' own volumes
        return _dense_file_walls(case, x, p.volumes(np.arange(p.n_particles)))
    if p.walls is not None and p.walls.model == "extrapolated":
        kernel = _kernel_of(case)
        layers = p.walls.layers or int(math.ceil(kernel.support_radius / p.spacing - 0.5))
        walls = wall_sites(p.n, p.dim, p.walls.sides, layers, p.spacing)
        return dense_with_extrapolated_walls(kernel, x, walls, p.volume)
    if p.walls is not None:
        return dense_with_mirror_walls(_kernel_of(case), x, p.extent, p.walls.sides, p.volume)
    if p.uniform_volume is None:  # a file's own volumes: the symmetrised S the run solves
        from sph_slepc.operator.reference import dense_symmetrised

        return dense_symmetrised(_kernel_of(case), x, p.volumes(np.arange(p.n_particles)), p.box)[1]
    return dense_minus_laplacian(_kernel_of(case), x, p.volume, p.box)


def _dense_file_walls(case, x: np.ndarray, V: np.ndarray) -> np.ndarray:
    """A file's fluid with its walls (mirror across the box's walled faces, or its own wall
    particles extrapolated), with per-particle volumes: V^½ (-L) V^-½, the matrix the run solves."""
    p = case.particles
    if p.walls.model == "mirror":
        A = dense_with_mirror_walls(_kernel_of(case), x, p.walls.lengths, p.walls.sides, V)
    else:
        A = dense_with_extrapolated_walls(_kernel_of(case), x, p.wall_particles(), V, p.wall_volumes())
    if p.uniform_volume is not None:
        return A
    root = np.sqrt(V)
    return root[:, None] * A / root[None, :]


def brute_force_surface_measure(kernel, criterion: str, x: np.ndarray, volumes: np.ndarray, box,
                                walls=None) -> np.ndarray:
    """The surface measure of every particle by direct sums over all pairs and every periodic
    image (written here, not ``operator/surface.py``): ``divergence`` ∇·r_a = −Σ_b V_b r_ab
    w'(r_ab), ``kernel-sum`` Σ_b V_b W_ab, the particle itself included (r = 0: w(0), and no
    term in the divergence); with ``walls`` ((lengths, sides)), over every mirror copy as well."""
    x = np.asarray(x, dtype=float)
    v = np.asarray(volumes, dtype=float)
    n, dim = x.shape
    R = kernel.support_radius
    if walls is None:
        sources = [(x + s, np.arange(n)) for s in periodic_shifts(R, box, dim)]
    else:
        copies = [(c, b) for b in range(n) for c in mirror_copies(x[b], walls[0], walls[1], R)]
        sources = [(np.array([c for c, _ in copies]), np.array([b for _, b in copies]))]
    out = np.zeros(n)
    for y, index in sources:
        d = x[:, None, :] - y[None, :, :]
        r = np.sqrt((d * d).sum(-1))
        inside = r < R
        rr = np.where(inside, r, 0.0)
        if criterion == "divergence":
            term = np.where(inside, -rr * kernel.dw(rr), 0.0)
        elif criterion == "kernel-sum":
            term = np.where(inside, kernel.w(rr), 0.0)
        else:
            raise ValueError(criterion)
        out += term @ v[index]
    return out


#: The default thresholds of the criteria (docs/theory.md, "Free surfaces"), written here.
DEFAULT_SURFACE_THRESHOLD = {"divergence": lambda dim: 0.75 * dim, "kernel-sum": lambda dim: 0.97}


def brute_force_surface(case) -> np.ndarray:
    """Mask of the particles on the free surface of a case with a surface criterion: the
    measure by :func:`brute_force_surface_measure` below the case's threshold (or the default)."""
    p, spec = case.particles, case.surface
    threshold = spec.threshold if spec.threshold is not None else DEFAULT_SURFACE_THRESHOLD[spec.criterion](p.dim)
    if p.walls is not None and p.walls.model == "unknowns":  # over fluid and wall; the fluid alone flagged
        x, is_wall = wall_unknowns_sites(case)
        v = np.full(len(x), p.spacing**p.dim)
        return (brute_force_surface_measure(_kernel_of(case), spec.criterion, x, v, None) < threshold) & ~is_wall
    index = np.arange(p.n_particles)
    if p.walls is not None and p.walls.model == "extrapolated" and hasattr(p, "path"):
        # a file's wall particles fill the supports by the walls: sources are fluid and walls
        x = np.concatenate([p.positions(index), p.wall_particles()])
        v = np.concatenate([p.volumes(index), p.wall_volumes()])
        return brute_force_surface_measure(_kernel_of(case), spec.criterion, x, v, None)[: p.n_particles] < threshold
    walls = None if p.walls is None else (p.walls.lengths, p.walls.sides)
    measure = brute_force_surface_measure(_kernel_of(case), spec.criterion, p.positions(index), p.volumes(index), p.box,
                                          walls)
    return measure < threshold


def brute_force_operator(case) -> tuple[np.ndarray, np.ndarray | None]:
    """The dense matrix the case solves, and the surface mask (None without Dirichlet): -L, or
    with ``free_surface: dirichlet`` its principal submatrix on the particles off the surface,
    found here by the criterion's direct sums over all pairs."""
    a = brute_force_case(case)
    if not case.surface.dirichlet:
        return a, None
    surface = brute_force_surface(case)
    keep = ~surface
    return a[np.ix_(keep, keep)], surface
