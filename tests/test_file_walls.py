"""Walls on particle files (``particles.walls`` with ``kind: file``): mirror walls across the faces
of ``particles.box``, extrapolated walls whose wall particles are a PySPH array, the particles a
field flags, or a second file.  Checked through the real pipeline on 1 and 2 ranks (the suite's
two passes) against the lattices' own walls, and against dense references written here: the
kernel (Wendland C2 in 2-D), the mirror images and the Shepard substitution (Adami, Hu & Adams,
J. Comput. Phys. 231 (2012), Eq. (27)) by all-pairs sums, the eigenvalues by LAPACK."""
import itertools
import math

import numpy as np
import pytest
import yaml
from particle_files import pysph_properties, write_csv, write_pysph_hdf5

from sph_slepc.config import CaseError, check_particles, load_case
from sph_slepc.particles import Lattice, ownership_range

petsc4py = pytest.importorskip("petsc4py")
from sph_slepc import cli  # noqa: E402
from sph_slepc.kernels import make_kernel  # noqa: E402
from sph_slepc.operator.laplacian import rows_of_range  # noqa: E402
from sph_slepc.operator.walls import wall_rows_of_range  # noqa: E402
from sph_slepc.output.results import read_results  # noqa: E402
from sph_slepc.pipeline import run_case  # noqa: E402

H = 2.0  # h/δr, δr = 1: the support R = 2h = 4
R = 2.0 * H
FACES = ("x-", "x+", "y-", "y+")


# -- the dense references (written here: no code of the package) -------------------------------
def kernel_w(r):
    """Wendland C2 in 2-D, w = 7/(4π h²) (1 − q/2)⁴ (1 + 2q), q = r/h < 2."""
    q = np.asarray(r) / H
    return np.where(q < 2.0, 7.0 / (4.0 * np.pi * H**2) * (1.0 - q / 2.0) ** 4 * (1.0 + 2.0 * q), 0.0)


def kernel_g(r):
    """G = −2 w'(r)/r = 10 σ (1 − q/2)³ / h², σ = 7/(4π h²) (Eq. (2) without the volume)."""
    q = np.asarray(r) / H
    return np.where(q < 2.0, 10.0 * 7.0 / (4.0 * np.pi * H**2) * (1.0 - q / 2.0) ** 3 / H**2, 0.0)


def images(point, lengths, sides):
    """``point`` and its mirror images across the walled faces ``sides`` of the box [0, L]:
    along an axis walled at both ends the even 2L-periodic copies ±x + 2mL, at one end the one
    reflection; only those within R of the box."""
    per_axis = []
    for j, (x, L) in enumerate(zip(point, lengths)):
        lower, upper = FACES[2 * j] in sides, FACES[2 * j + 1] in sides
        copies = [x]
        if lower and upper:
            for m in range(-3, 4):
                copies += [c for c in (x + 2 * m * L, -x + 2 * m * L) if c != x and -R < c < L + R]
        elif lower and -x > -R:
            copies.append(-x)
        elif upper and 2 * L - x < L + R:
            copies.append(2 * L - x)
        per_axis.append(copies)
    return [np.array(c) for c in itertools.product(*per_axis)]


def dense_mirror(x, V, lengths, sides):
    """−L = D − G V of the fluid with its mirror images (each carries its source's p and V_b)."""
    n = len(x)
    A = np.zeros((n, n))
    for b in range(n):
        for c in images(x[b], lengths, sides):
            r = np.linalg.norm(x - c, axis=1)
            W = np.where((r < R) & (np.arange(n) != b), kernel_g(r) * V[b], 0.0)
            A[:, b] -= W
            A[np.arange(n), np.arange(n)] += W
    return A


def dense_pairs(x, V):
    """−L = D − G V over every pair of the points ``x`` (no image), by loops."""
    n = len(x)
    A = np.zeros((n, n))
    for a in range(n):
        r = np.linalg.norm(x - x[a], axis=1)
        W = np.where((r < R) & (np.arange(n) != a), kernel_g(r) * V, 0.0)
        A[a] -= W
        A[a, a] += W.sum()
    return A


def dense_extrapolated(x, V, walls, Vw):
    """−L of the fluid plus Σ_w W_aw (p_a − p_w), p_w = Σ_f V_f w(r_wf) p_f / Σ_f V_f w(r_wf), W_aw =
    G(r_aw) V_w: all pairs, by loops."""
    A = dense_pairs(x, V)
    for w, vw in zip(walls, Vw):
        r = np.linalg.norm(x - w, axis=1)
        if not (r < R).any():
            continue
        S = np.where(r < R, V * kernel_w(r), 0.0)
        S /= S.sum()
        for a in np.flatnonzero(r < R):
            A[a, a] += kernel_g(r[a]) * vw
            A[a] -= kernel_g(r[a]) * vw * S
    return A


def similar(A, V):
    """V^½ A V^-½ (the symmetrised form the run solves with per-particle volumes)."""
    root = np.sqrt(V)
    return root[:, None] * A / root[None, :]


def box_sites(n, layers, sides):
    """The sites (k + ½) of a square lattice outside the box [0, n]² only across ``sides``,
    ``layers`` deep (written here by loops)."""
    out = []
    for k in itertools.product(range(-layers, n + layers), repeat=2):
        outside = [j for j in range(2) if not 0 <= k[j] < n]
        if outside and all(FACES[2 * j] in sides if k[j] < 0 else FACES[2 * j + 1] in sides for j in outside):
            out.append([k[0] + 0.5, k[1] + 0.5])
    return np.array(out)


LAYERS = math.ceil(R - 0.5)  # wall layers a support of R needs: the lattice's own default


def coupled(x, walls):
    """How many wall particles have a fluid particle within R."""
    return sum(bool((np.linalg.norm(x - w, axis=1) < R).any()) for w in walls)


# -- the files ---------------------------------------------------------------------------------
def fluid_set(n, jitter=0.0, seed=3):
    """An n × n square set at (k + ½) δr, jittered within jitter·δr (inside the box [0, n]²), with
    m and ρ (V = m/ρ, 1 when not jittered)."""
    x = Lattice(2, n, periodic=False, jitter=jitter, seed=seed).positions(np.arange(n * n))
    rng = np.random.default_rng(seed)
    spread = 0.1 if jitter else 0.0
    return x, {"m": 1.0 + spread * rng.random(len(x)), "rho": np.ones(len(x))}


def wall_fields(w, spread=0.0, seed=4):
    rng = np.random.default_rng(seed)
    return {"m": 1.0 + spread * rng.random(len(w)), "rho": np.ones(len(w))}


def write_arrays(path, arrays):
    write_pysph_hdf5(path, {name: pysph_properties(x, f) for name, (x, f) in arrays.items()})


def case_of(write_case, particles, solve=None, **output):
    data = {"particles": particles, "kernel": {"name": "wendland-c2", "h_over_dr": H},
            "solve": {"spectrum": "full", "tol": 1e-10, **(solve or {})},
            "output": {"plots": False, "report": False, **output}}
    case = load_case(write_case(data))
    check_particles(case)
    return case


def file_particles(path, n, walls, volumes="m/rho", box=True):
    p = {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0, "volumes": volumes, "walls": walls}
    return {**p, "box": [float(n), float(n)]} if box else p


def lattice_particles(n, model, sides=None):
    walls = {"model": model} if sides is None else {"model": model, "sides": list(sides)}
    return {"kind": "lattice", "dim": 2, "n": n, "periodic": False, "walls": walls}


def in_global_order(A, p):
    """A dense matrix in the file's order as the set's global order (``source_index``)."""
    k = p.source_index
    return A[np.ix_(k, k)]


def own_rows(case, comm):
    """This rank's rows of the operator the run solves, as the assembly builds them."""
    p = case.particles
    kernel = make_kernel("wendland-c2", 2, H, 1.0)
    start, end = ownership_range(p.n_particles, comm.rank, comm.size)
    rows = rows_of_range(p, kernel, start, end).to_scipy()
    if p.walls.model == "extrapolated":
        rows = rows + wall_rows_of_range(p, kernel, start, end)
    return start, end, rows.toarray()


# -- mirror walls ------------------------------------------------------------------------------
@pytest.mark.parametrize("sides", [None, ("x-", "x+", "y-")])
def test_mirror_walls_on_a_lattice_file_are_the_lattices(comm, write_case, tmp_path, sides):
    """A file holding a perfect 8 × 8 lattice (fluid) and a solid array (which mirror walls do
    not read) with walls: mirror on its box: κ and the spectrum are the lattice's walls-mirror
    ones, and the dense reference's."""
    n = 8
    x, fields = fluid_set(n)
    path = tmp_path / "lattice.hdf5"
    write_arrays(path, {"fluid": (x, fields), "solid": (box_sites(n, 2, FACES), wall_fields(box_sites(n, 2, FACES)))})
    walls = {"model": "mirror"} if sides is None else {"model": "mirror", "sides": list(sides)}
    from_file = run_case(case_of(write_case, file_particles(path, n, walls)), comm, quiet=True)
    lattice = run_case(case_of(write_case, lattice_particles(n, "mirror", sides)), comm, quiet=True)
    exact = np.linalg.eigvalsh(dense_mirror(x, fields["m"] / fields["rho"], (n, n), sides or FACES))
    assert from_file.condition_number == pytest.approx(lattice.condition_number, rel=1e-12)
    assert from_file.condition_number == pytest.approx(exact[-1] / exact[1], rel=1e-9)
    np.testing.assert_allclose(from_file.eigenvalues, exact, rtol=0, atol=1e-12 * exact[-1])
    np.testing.assert_allclose(from_file.eigenvalues, lattice.eigenvalues, rtol=0, atol=1e-12 * exact[-1])
    assert from_file.operator == "mirror" and from_file.walls.startswith("mirror walls on x-, x+, y-")
    assert not from_file.periodic and from_file.n_wall_particles == -1  # mirror walls read no wall particle


def test_mirror_walls_with_per_particle_volumes(comm, write_case, tmp_path):
    """A jittered set with its own m/ρ in a tank (walls x-, x+, y-): the rows on this rank and the
    whole spectrum are those of V^½ (−L) V^-½ with the images carrying their sources' volumes."""
    n, sides = 9, ("x-", "x+", "y-")
    x, fields = fluid_set(n, jitter=0.3)
    path = tmp_path / "jittered.hdf5"
    write_arrays(path, {"fluid": (x, fields)})
    case = case_of(write_case, file_particles(path, n, {"model": "mirror", "sides": list(sides)}))
    V = fields["m"] / fields["rho"]
    A = in_global_order(similar(dense_mirror(x, V, (n, n), sides), V), case.particles)
    start, end, rows = own_rows(case, comm)
    np.testing.assert_allclose(rows, A[start:end], rtol=0, atol=1e-14 * np.abs(A).max())
    exact = np.linalg.eigvalsh(A)
    r = run_case(case, comm, quiet=True)
    np.testing.assert_allclose(r.eigenvalues, exact, rtol=0, atol=1e-12 * exact[-1])
    assert r.lambda_min == pytest.approx(exact[1], rel=1e-9) and r.lambda_max == pytest.approx(exact[-1], rel=1e-9)


def test_an_isolated_fluid_particle_is_its_own_component(comm, write_case, tmp_path):
    """A fluid particle with no neighbour within the support is treated as in a file without walls:
    its own connected component, its indicator deflated (counted), λ_min the others'."""
    n = 8
    x, fields = fluid_set(n)
    lone = np.array([[n - 0.5, n + 7.5]])  # beyond the free top face, 8 δr above the fluid
    path = tmp_path / "lone.hdf5"
    write_arrays(path, {"fluid": (np.vstack([x, lone]), {k: np.r_[v, 1.0] for k, v in fields.items()})})
    r = run_case(case_of(write_case, file_particles(path, n, {"model": "mirror", "sides": ["x-", "x+", "y-"]})),
                 comm, quiet=True)
    alone = run_case(case_of(write_case, lattice_particles(n, "mirror", ("x-", "x+", "y-"))), comm, quiet=True)
    assert r.n_components == 2 and r.lambda_min == pytest.approx(alone.lambda_min, rel=1e-9)


# -- extrapolated walls ------------------------------------------------------------------------
def test_extrapolated_walls_from_a_solid_array_are_the_lattices(comm, write_case, tmp_path):
    """A file holding the 8 × 8 lattice as fluid and the lattice's wall sites (4 layers, the
    default of R = 4 δr) as its solid array: this rank's rows are the dense Shepard substitution's,
    and κ_eig, κ₂ and the spectrum are the lattice's extrapolated ones."""
    n = 8
    x, fields = fluid_set(n)
    walls = box_sites(n, LAYERS, FACES)
    path = tmp_path / "lattice.hdf5"
    write_arrays(path, {"fluid": (x, fields), "solid": (walls, wall_fields(walls))})
    case = case_of(write_case, file_particles(path, n, {"model": "extrapolated", "array": "solid"}),
                   solve={"tol": 1e-9})
    A = dense_extrapolated(x, np.ones(len(x)), walls, np.ones(len(walls)))
    start, end, rows = own_rows(case, comm)
    np.testing.assert_allclose(rows, in_global_order(A, case.particles)[start:end], rtol=0,
                               atol=1e-14 * np.abs(A).max())
    from_file = run_case(case, comm, quiet=True)
    lattice = run_case(case_of(write_case, lattice_particles(n, "extrapolated"), solve={"tol": 1e-9}), comm,
                       quiet=True)
    magnitude = np.sort(np.abs(np.linalg.eigvals(A)))
    sv = np.linalg.svd(A, compute_uv=False)
    assert from_file.condition_number == pytest.approx(lattice.condition_number, rel=2e-9)
    assert from_file.condition_number == pytest.approx(magnitude[-1] / magnitude[1], rel=2e-9)
    assert from_file.condition_number_2 == pytest.approx(sv[0] / sv[-2], rel=2e-9)
    np.testing.assert_allclose(np.sort(np.abs(from_file.eigenvalues)), magnitude, atol=1e-10 * magnitude[-1])
    assert not from_file.symmetric and from_file.operator == "extrapolated"
    # every site of 4 layers is read; the corner ones beyond R of every fluid particle are left out
    used = coupled(x, walls)
    assert used < len(walls)
    assert (from_file.n_wall_particles, from_file.n_wall_particles_used) == (len(walls), used)
    assert (lattice.n_wall_particles, lattice.n_wall_particles_used) == (len(walls), used)


def test_extrapolated_walls_with_their_own_volumes(comm, write_case, tmp_path):
    """A jittered fluid with its own m/ρ in a tank, wall particles with their own m/ρ (and a few far
    from any fluid, which are left out): W_aw takes V_w, the Shepard weights V_f; the rows are those
    of V^½ (−L + C) V^-½ and the spectrum is −L + C's."""
    n, sides = 9, ("x-", "x+", "y-")
    x, fields = fluid_set(n, jitter=0.3)
    walls = box_sites(n, LAYERS, sides)
    far = np.array([[-30.5, 0.5], [40.5, 2.5]])
    wf = wall_fields(np.vstack([walls, far]), spread=0.2)
    path = tmp_path / "tank.hdf5"
    write_arrays(path, {"fluid": (x, fields), "boundary": (np.vstack([walls, far]), wf)})
    case = case_of(write_case, file_particles(path, n, {"model": "extrapolated", "array": "boundary",
                                                        "sides": list(sides)}), solve={"tol": 1e-9})
    V, Vw = fields["m"] / fields["rho"], wf["m"] / wf["rho"]
    A = dense_extrapolated(x, V, np.vstack([walls, far]), Vw)
    np.testing.assert_allclose(A.sum(axis=1), 0.0, atol=1e-13 * np.abs(A).max())
    start, end, rows = own_rows(case, comm)
    np.testing.assert_allclose(rows, in_global_order(similar(A, V), case.particles)[start:end], rtol=0,
                               atol=1e-14 * np.abs(A).max())
    r = run_case(case, comm, quiet=True)
    magnitude = np.sort(np.abs(np.linalg.eigvals(A)))
    assert r.condition_number == pytest.approx(magnitude[-1] / magnitude[1], rel=2e-9)
    np.testing.assert_allclose(np.sort(np.abs(r.eigenvalues)), magnitude, atol=1e-10 * magnitude[-1])
    assert (r.n_wall_particles, r.n_wall_particles_used) == (len(walls) + 2, coupled(x, walls))


def test_a_nearly_detached_particle_with_extrapolated_walls(comm, write_case, tmp_path, capsys):
    """An 8 × 8 fluid in a tank of extrapolated walls and one particle above its free top held by a
    single pair just inside the support: the run names it, and κ₂ ≥ max |D_b| / (‖A v‖/‖v‖), v its
    indicator less the null vector, holds against the SVD of the dense Shepard substitution."""
    n, sides = 8, ("x-", "x+", "y-")
    x, fields = fluid_set(n)
    stray = np.array([[3.5, n - 0.5 + R - 0.02]])  # only (3.5, 7.5) within its support
    x = np.vstack([x, stray])
    walls = box_sites(n, LAYERS, sides)
    path = tmp_path / "stray.hdf5"
    write_arrays(path, {"fluid": (x, {k: np.r_[v, 1.0] for k, v in fields.items()}),
                        "solid": (walls, wall_fields(walls))})
    case = case_of(write_case, file_particles(path, n, {"model": "extrapolated", "array": "solid"}, box=False),
                   solve={"tol": 1e-6, "spectrum": "none"})
    capsys.readouterr()
    r = run_case(case, comm)
    said = capsys.readouterr().out
    sv = np.linalg.svd(dense_extrapolated(x, np.ones(len(x)), walls, np.ones(len(walls))), compute_uv=False)
    kappa_2 = sv[0] / sv[-2]  # one null vector, the constant
    assert kappa_2 > 1e6
    assert 0.1 * kappa_2 <= r.kappa_lower_bound <= kappa_2 * (1 + 1e-9)
    assert r.n_detached == 1
    if comm.rank == 0:
        assert "is nearly detached" in said and "κ₂ ≥" in said and "3.5, 11.48" in said


# -- wall particles as unknowns ---------------------------------------------------------------
def dense_union(points, V):
    """V^½ (−L) V^-½ over every pair of ``points`` (fluid and wall alike, no image), by loops."""
    return similar(dense_pairs(points, V), V)


def test_unknowns_walls_from_a_solid_array(comm, write_case, tmp_path):
    """A file holding the 8 × 8 lattice as fluid and the lattice's 4 wall layers as its solid array,
    with walls: {model: unknowns, array: solid}: every wall particle is an unknown with the fluid's
    rows; the spectrum is the lattice's unknowns one and the dense reference's; with their own m/ρ
    (jittered fluid, wall masses spread) the run solves V^½ (−L) V^-½ of the union."""
    n = 8
    x, fields = fluid_set(n)
    walls = box_sites(n, LAYERS, FACES)
    path = tmp_path / "lattice.hdf5"
    write_arrays(path, {"fluid": (x, fields), "solid": (walls, wall_fields(walls))})
    from_file = run_case(case_of(write_case, file_particles(path, n, {"model": "unknowns", "array": "solid"})),
                         comm, quiet=True)
    lattice = run_case(case_of(write_case, lattice_particles(n, "unknowns")), comm, quiet=True)
    exact = np.linalg.eigvalsh(dense_union(np.vstack([x, walls]), np.ones(len(x) + len(walls))))
    assert (from_file.n_fluid, from_file.n_wall) == (n * n, len(walls)) and from_file.operator == "unknowns"
    assert from_file.symmetric and from_file.n_particles == n * n + len(walls)
    np.testing.assert_allclose(from_file.eigenvalues, exact, rtol=0, atol=1e-12 * exact[-1])
    np.testing.assert_allclose(from_file.eigenvalues, lattice.eigenvalues, rtol=0, atol=1e-12 * exact[-1])
    assert from_file.condition_number == pytest.approx(exact[-1] / exact[1], rel=1e-9)

    x, fields = fluid_set(n, jitter=0.3)
    wf = wall_fields(walls, spread=0.2)
    path = tmp_path / "jittered.hdf5"
    write_arrays(path, {"fluid": (x, fields), "solid": (walls, wf)})
    r = run_case(case_of(write_case, file_particles(path, n, {"model": "unknowns", "array": "solid"})), comm,
                 quiet=True)
    V = np.r_[fields["m"] / fields["rho"], wf["m"] / wf["rho"]]
    exact = np.linalg.eigvalsh(dense_union(np.vstack([x, walls]), V))
    np.testing.assert_allclose(r.eigenvalues, exact, rtol=0, atol=1e-12 * exact[-1])
    assert r.lambda_min == pytest.approx(exact[1], rel=1e-9) and r.lambda_max == pytest.approx(exact[-1], rel=1e-9)


def test_unknowns_walls_on_a_file_take_no_field(write_case, tmp_path):
    """A field-based surface criterion with unknowns walls on a file is one line naming the key."""
    n = 6
    x, fields = fluid_set(n)
    walls = box_sites(n, LAYERS, ("x-", "x+", "y-"))
    path = tmp_path / "tank.hdf5"
    write_arrays(path, {"fluid": (x, {**fields, "flag": np.zeros(len(x))}), "solid": (walls, wall_fields(walls))})
    particles = {**file_particles(path, n, {"model": "unknowns", "array": "solid", "sides": ["x-", "x+", "y-"]}),
                 "free_surface": "dirichlet", "surface_criterion": "flag"}
    data = {"particles": particles, "kernel": {"name": "wendland-c2", "h_over_dr": H}}
    with pytest.raises(CaseError, match="particles.surface_criterion: names a field") as err:
        check_particles(load_case(write_case(data)))
    assert len(str(err.value).splitlines()) == 1


def test_three_sources_of_one_set_of_wall_particles(comm, write_case, tmp_path):
    """The same fluid and wall particles as a PySPH file's solid array, as a CSV's Type field
    (fluid 3, walls 0 and 1), as a CSV's non-zero flag field, and as a second file: one
    operator (κ_eig to the solve's tolerance), the dense reference's κ, and the results file
    saying where the wall particles came from."""
    n = 7
    x, fields = fluid_set(n)
    walls = box_sites(n, LAYERS, FACES)
    both = np.vstack([x, walls])
    kind = np.r_[np.full(len(x), 3.0), np.where(np.arange(len(walls)) % 2, 0.0, 1.0)]
    write_arrays(tmp_path / "arrays.hdf5", {"fluid": (x, fields), "solid": (walls, wall_fields(walls))})
    write_csv(tmp_path / "typed.csv", both, {"Type": kind, "wall": (kind != 3.0).astype(float)})
    write_arrays(tmp_path / "fluid.hdf5", {"fluid": (x, fields)})
    write_csv(tmp_path / "walls.csv", walls, {})
    sources = {
        "array solid": ("arrays.hdf5", {"array": "solid"}, "m/rho"),
        "field Type in {0, 1}": ("typed.csv", {"field": "Type", "values": [0, 1]}, "uniform"),
        "field wall non-zero": ("typed.csv", {"field": "wall"}, "uniform"),
        "file walls.csv": ("fluid.hdf5", {"path": "walls.csv"}, "uniform"),
    }
    magnitude = np.sort(np.abs(np.linalg.eigvals(dense_extrapolated(x, np.ones(len(x)), walls, np.ones(len(walls))))))
    for described, (name, source, volumes) in sources.items():
        case_path = write_case({"particles": file_particles(tmp_path / name, n, {"model": "extrapolated", **source},
                                                            volumes=volumes, box=False),
                                "kernel": {"h_over_dr": H}, "solve": {"tol": 1e-9},
                                "output": {"plots": False, "report": False}}, name=f"{name}.yaml")
        out = tmp_path / f"{described.replace(' ', '_')}.h5"
        assert cli.main([case_path, "--output", str(out), "--quiet"]) == 0
        if comm.rank == 0:  # the file rank 0 wrote
            r = read_results(str(out))
            assert r["condition_number"] == pytest.approx(magnitude[-1] / magnitude[1], rel=2e-9), described
            assert r["operator"] == "extrapolated" and r["wall_source"] == described
            assert r["walls"] == f"extrapolated walls (wall particles: {described})"
            assert (r["n_particles"], r["n_wall_particles"], r["n_wall_particles_used"]) == (
                n * n, len(walls), coupled(x, walls))


# -- bad input ---------------------------------------------------------------------------------
@pytest.fixture
def sample(tmp_path):
    """A fluid + solid PySPH file, a CSV with a Type field, a solid array without masses."""
    n = 6
    x, fields = fluid_set(n)
    walls = box_sites(n, 2, FACES)
    write_arrays(tmp_path / "set.hdf5", {"fluid": (x, fields), "solid": (walls, wall_fields(walls))})
    write_arrays(tmp_path / "bare.hdf5", {"fluid": (x, fields), "solid": (walls, {})})
    write_arrays(tmp_path / "on-fluid.hdf5", {"fluid": (x, fields), "solid": (np.vstack([walls, x[:1]]),
                                                                             wall_fields(np.vstack([walls, x[:1]])))})
    write_csv(tmp_path / "typed.csv", np.vstack([x, walls]), {"Type": np.r_[np.full(len(x), 3.0), np.zeros(len(walls))]})
    return tmp_path, n


BAD = [  # (particles given, the key named, words of what is allowed)
    ({"walls": {"model": "extrapolated", "array": "boundary"}}, "particles.walls.array", "the file has fluid, solid"),
    ({"path": "typed.csv", "volumes": "uniform", "walls": {"model": "extrapolated", "field": "kind"}},
     "particles.walls.field", "fields: Type"),
    ({"path": "typed.csv", "volumes": "uniform", "walls": {"model": "extrapolated", "field": "Type", "values": [1, 2]}},
     "particles.walls.values", "flags no particle (the field takes 0, 3)"),
    ({"box": None, "walls": {"model": "mirror"}}, "particles.box", "mirror walls need the box"),
    ({"walls": {"model": "mirror", "array": "solid"}}, "particles.walls.array", "for model: extrapolated"),
    ({"walls": {"model": "mirror"}, "outside_box": "wrap"}, "particles.outside_box", "no periodic side"),
    ({"walls": {"model": "extrapolated"}}, "particles.walls", "exactly one of array"),
    ({"walls": {"model": "extrapolated", "array": "solid", "field": "Type"}}, "particles.walls",
     "exactly one of array"),
    ({"walls": {"model": "extrapolated", "array": "solid", "layers": 2}}, "particles.walls.layers",
     "a file's wall particles are its own"),
    ({"walls": {"model": "extrapolated", "path": "none.csv"}}, "particles.walls.path", "no such file"),
    ({"box": [6.0, 5.0], "walls": {"model": "mirror"}}, "particles.box", "beyond the walled face y+"),
    ({"path": "on-fluid.hdf5", "walls": {"model": "extrapolated", "array": "solid"}}, "particles.walls.array",
     "at the position of fluid particle"),
    ({"path": "bare.hdf5", "walls": {"model": "extrapolated", "array": "solid"}}, "particles.volumes",
     "of the wall particles, array solid"),
    ({"box": None, "walls": {"model": "extrapolated", "array": "solid", "sides": ["x-"]}}, "particles.walls.sides",
     "give the box"),
]


@pytest.mark.parametrize("given, key, words", BAD, ids=[f"{k}:{w[:24]}" for _, k, w in BAD])
def test_bad_file_walls_are_one_line_exit_2_and_no_results(comm, sample, capsys, given, key, words):
    folder, n = sample
    particles = {"kind": "file", "path": "set.hdf5", "dim": 2, "spacing": 1.0, "box": [float(n), float(n)],
                 "volumes": "m/rho", **given}
    particles = {k: v for k, v in particles.items() if v is not None}
    case = folder / "bad.yaml"  # each rank's own folder (pytest's tmp_path), the same files
    case.write_text(yaml.safe_dump({"particles": particles, "output": {"plots": False}}))
    out = folder / "never.h5"
    assert cli.main([str(case), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1, err
        assert str(case) in err and f"{key}:" in err and words in err, err
    assert not out.exists()


def test_walls_on_a_periodic_lattice_side_are_one_line_exit_2(comm, tmp_path, capsys):
    case = tmp_path / "periodic.yaml"
    case.write_text(yaml.safe_dump({"particles": {**lattice_particles(6, "mirror"), "periodic": True}}))
    assert cli.main([str(case), "--output", str(tmp_path / "never.h5")]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert len(err.strip().splitlines()) == 1 and "particles.walls: a periodic side cannot have a wall" in err
    assert not (tmp_path / "never.h5").exists()


def test_a_lattice_takes_no_file_wall_keys(write_case):
    path = write_case({"particles": lattice_particles(6, "extrapolated") | {"walls": {"model": "extrapolated",
                                                                                      "array": "solid"}}})
    with pytest.raises(CaseError, match=r"particles\.walls\.array: names a file's wall particles") as err:
        load_case(path)
    assert len(str(err.value).splitlines()) == 1 and path in str(err.value)
