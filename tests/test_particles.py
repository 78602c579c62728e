"""Particle sets, neighbour candidates and the local assembly (NumPy only, no PETSc)."""
import numpy as np
import pytest
from conftest import dense_minus_laplacian

from sph_slepc.kernels import make_kernel
from sph_slepc.operator.laplacian import assemble_rows
from sph_slepc.operator.neighbours import stable_argsort
from sph_slepc.particles import Lattice, ownership_range
from sph_slepc.operator.reference import dense_symmetrised


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_cubic_lattice_positions_follow_the_paper(dim):
    lat = Lattice(dim, 5, spacing=0.3)
    x = lat.positions(np.arange(lat.n_particles))
    assert x.shape == (5**dim, dim)
    k = np.stack(np.unravel_index(np.arange(5**dim), (5,) * dim), axis=1)
    np.testing.assert_allclose(x, (k + 0.5) * 0.3)  # r_a = (k_a + 1/2) δr
    np.testing.assert_allclose(lat.box, 1.5)


@pytest.mark.parametrize("packing,dim,basis", [("hexagonal", 2, 2), ("bcc", 3, 2), ("fcc", 3, 4)])
def test_packings_have_the_density_of_the_cubic_lattice(packing, dim, basis):
    lat = Lattice(dim, 3, spacing=1.0, packing=packing)
    assert lat.n_particles == basis * 3**dim
    assert np.prod(lat.extent) == pytest.approx(lat.n_particles * lat.volume)
    x = lat.positions(np.arange(lat.n_particles))
    assert np.all((x >= 0) & (x < lat.extent))
    # every particle sees the same nearest-neighbour distance (a Bravais lattice)
    d = x[:, None, :] - x[None, :, :]
    d -= np.round(d / lat.extent) * lat.extent
    r = np.sqrt((d * d).sum(-1)) + np.eye(len(x)) * 1e9
    nearest = {"hexagonal": np.sqrt(2 / np.sqrt(3)), "bcc": 2 ** (1 / 3) * np.sqrt(3) / 2,
               "fcc": 4 ** (1 / 3) / np.sqrt(2)}[packing]
    np.testing.assert_allclose(r.min(1), nearest, rtol=1e-12)


def test_jitter_is_reproducible_whatever_the_subset_asked():
    lat = Lattice(2, 70, jitter=0.2, seed=7)  # 4900 particles: two random blocks
    everything = lat.positions(np.arange(lat.n_particles))
    some = np.array([4899, 3, 4096, 4095, 17])
    np.testing.assert_array_equal(lat.positions(some), everything[some])
    perfect = Lattice(2, 70).positions(np.arange(lat.n_particles))
    d = everything - perfect
    d -= np.round(d / lat.box) * lat.box
    moved = np.linalg.norm(d, axis=1)
    assert moved.max() <= 0.2 + 1e-12 and moved.mean() > 0.1  # uniform in the ball: mean 2/3·0.2
    assert not np.array_equal(everything, Lattice(2, 70, jitter=0.2, seed=8).positions(np.arange(4900)))


def test_jitter_of_an_index_is_its_blocks_stream_in_any_order():
    # the reference draws each block of 4096 indices' stream itself (a unit ball's point:
    # a normal direction scaled by u^(1/d)), for indices unsorted, repeated and over many blocks
    lat = Lattice(2, 300, jitter=0.25, seed=3)
    rng = np.random.default_rng(11)
    indices = np.r_[rng.integers(0, lat.n_particles, 3000), 89999, 0, 4096, 4095, 4096, np.arange(40000, 41000)]
    perfect = Lattice(2, 300).positions(indices)
    want = np.empty((len(indices), 2))
    for k, index in enumerate(indices):
        stream = np.random.default_rng([3, int(index) // 4096])
        direction = stream.standard_normal((4096, 2))
        radius = stream.random(4096) ** 0.5
        a = int(index) % 4096
        want[k] = direction[a] * (radius[a] / np.sqrt(direction[a] @ direction[a]))
    np.testing.assert_array_equal(lat.positions(indices), np.mod(perfect + 0.25 * want, lat.box))


@pytest.mark.parametrize("periodic,jitter", [(True, 0.0), (False, 0.0), (True, 0.3), (False, 0.3)])
def test_neighbour_candidates_contain_every_neighbour(periodic, jitter):
    lat = Lattice(2, 12, periodic=periodic, jitter=jitter, seed=1)
    x = lat.positions(np.arange(lat.n_particles))
    R = 2.6
    for start, end in [(0, 30), (50, 97), (120, 144)]:
        cand = set(lat.neighbour_candidates(start, end, R))
        d = x[start:end, None, :] - x[None, :, :]
        if periodic:
            d -= np.round(d / lat.box) * lat.box
        near = np.nonzero((np.sqrt((d * d).sum(-1)) < R).any(0))[0]
        assert set(near) <= cand
        assert set(range(start, end)) <= cand


CASES = [
    # (dim, n, periodic, jitter, packing, kernel, h/δr)
    (1, 12, True, 0.0, "cubic", "wendland-c2", 2.0),
    (2, 8, True, 0.0, "cubic", "wendland-c2", 2.0),
    (2, 4, True, 0.0, "cubic", "wendland-c4", 2.0),  # support 4δr = box: every image counts
    (3, 5, True, 0.0, "cubic", "cubic-spline", 1.5),
    (2, 9, False, 0.0, "cubic", "quintic-spline", 1.2),
    (2, 9, True, 0.25, "cubic", "gaussian", 1.0),
    (2, 9, False, 0.25, "cubic", "wendland-c6", 1.8),
    (2, 4, True, 0.0, "hexagonal", "wendland-c2", 2.0),
    (3, 2, True, 0.0, "fcc", "wendland-c2", 1.3),
]


@pytest.mark.parametrize("dim,n,periodic,jitter,packing,kname,h", CASES)
def test_rows_assembled_in_blocks_equal_the_brute_force_matrix(dim, n, periodic, jitter, packing, kname, h):
    lat = Lattice(dim, n, periodic=periodic, jitter=jitter, packing=packing, seed=3)
    kernel = make_kernel(kname, dim, h)
    N = lat.n_particles
    reference = dense_minus_laplacian(kernel, lat.positions(np.arange(N)), lat.volume, lat.box)
    for size in (1, 3):  # the rows of three "ranks" stacked are the matrix
        blocks = []
        for rank in range(size):
            s, e = ownership_range(N, rank, size)
            cand = lat.neighbour_candidates(s, e, kernel.support_radius)
            rows = assemble_rows(kernel, lat.volume, s, lat.positions(np.arange(s, e)),
                                 lat.positions(cand), cand, N, lat.box)
            for a in range(rows.n_rows):  # columns sorted within each row, in both blocks
                for ptr, idx in ((rows.diag_indptr, rows.diag_indices), (rows.off_indptr, rows.off_indices)):
                    assert np.all(np.diff(idx[ptr[a]:ptr[a + 1]]) > 0)
            assert np.all((rows.diag_indices >= 0) & (rows.diag_indices < e - s))
            assert not np.any((rows.off_indices >= s) & (rows.off_indices < e))
            blocks.append(rows.to_scipy().toarray())
        A = np.vstack(blocks)
        np.testing.assert_allclose(A, reference, rtol=0, atol=1e-13 * np.abs(reference).max())
    np.testing.assert_allclose(A, A.T, atol=1e-15 * np.abs(A).max())
    assert np.abs(A.sum(1)).max() < 1e-13 * np.abs(A).max()  # diagonal = minus off-diagonal sum
    assert np.all(A - np.diag(np.diag(A)) <= 0)


@pytest.mark.parametrize("bound", [1, 2, 65535, 65536, 65537, 2**32 - 1, 2**40 + 7])
def test_the_radix_argsort_is_numpys_stable_argsort(bound):
    rng = np.random.default_rng(bound % 1000)
    key = rng.integers(0, bound, 5000, dtype=np.int64)
    key[::7] = key[0]  # ties keep their input order
    np.testing.assert_array_equal(stable_argsort(key, bound), np.argsort(key, kind="stable"))


@pytest.mark.parametrize("periodic", [True, False])
def test_rows_do_not_depend_on_the_order_of_the_sources(periodic):
    lat = Lattice(2, 9, periodic=periodic, jitter=0.2, seed=5)
    kernel = make_kernel("wendland-c2", 2, 2.0)
    N = lat.n_particles
    s, e = ownership_range(N, 0, 2)
    cand = lat.neighbour_candidates(s, e, kernel.support_radius)
    shuffled = np.random.default_rng(0).permutation(cand)
    own = lat.positions(np.arange(s, e))
    a = assemble_rows(kernel, lat.volume, s, own, lat.positions(cand), cand, N, lat.box)
    b = assemble_rows(kernel, lat.volume, s, own, lat.positions(shuffled), shuffled, N, lat.box)
    assert (a.to_scipy() != b.to_scipy()).nnz == 0
    for ptr, idx in ((b.diag_indptr, b.diag_indices), (b.off_indptr, b.off_indices)):
        assert all(np.all(np.diff(idx[ptr[r]:ptr[r + 1]]) > 0) for r in range(b.n_rows))


def test_rows_refuse_sources_without_the_own_particles():
    lat = Lattice(2, 6, jitter=0.1, seed=2)
    kernel = make_kernel("wendland-c2", 2, 2.0)
    N = lat.n_particles
    cand = np.setdiff1d(lat.neighbour_candidates(0, 10, kernel.support_radius), [3])
    with pytest.raises(ValueError, match="own particles"):
        assemble_rows(kernel, lat.volume, 0, lat.positions(np.arange(10)), lat.positions(cand), cand, N, lat.box)


@pytest.mark.parametrize("box", [None, (7.0, 5.0)])
def test_file_particles_are_sorted_in_space_and_find_their_neighbours(tmp_path, box):
    meshio = pytest.importorskip("meshio")
    from sph_slepc.particles import FileParticles

    rng = np.random.default_rng(3)
    pts = rng.random((300, 2)) * [7.0, 5.0]
    path = str(tmp_path / "p.vtu")
    meshio.write_points_cells(path, np.c_[pts, np.zeros(300)], [("vertex", np.arange(300)[:, None])])
    p = FileParticles(path, 2, 0.3, box)
    x = p.positions(np.arange(300))
    np.testing.assert_allclose(x, pts[p.source_index], rtol=1e-12)
    assert sorted(p.source_index) == list(range(300))
    R = 0.9
    for start, end in [(0, 75), (75, 150), (150, 300)]:
        cand = set(p.neighbour_candidates(start, end, R))
        d = x[start:end, None, :] - x[None, :, :]
        if box is not None:
            d -= np.round(d / np.array(box)) * np.array(box)
        near = np.nonzero((np.sqrt((d * d).sum(-1)) < R).any(0))[0]
        assert set(near) <= cand and set(range(start, end)) <= cand
        assert len(cand) < 300  # a Morton block is compact: not every particle is a candidate


@pytest.mark.parametrize("periodic", [True, False])
def test_rows_with_per_particle_volumes_are_the_symmetrised_laplacian(periodic):
    """With volumes V_b, the rows are S = D - V^½ G V^½ (D_a = Σ_b G_ab V_b): similar to
    -L = D - G V of Eq. (1), so the same spectrum, with null vector V^½ 1."""
    lat = Lattice(2, 7, periodic=periodic, jitter=0.2, seed=5)
    kernel = make_kernel("wendland-c2", 2, 1.5)
    N = lat.n_particles
    x = lat.positions(np.arange(N))
    V = np.random.default_rng(1).uniform(0.75, 1.25, N)
    G = dense_minus_laplacian(kernel, x, 1.0, lat.box)  # = diag(Σ G) - G with unit volume
    G = np.diag(np.diag(G)) - G  # G_ab, zero diagonal
    minus_L = np.diag(G @ V) - G * V[None, :]
    blocks = []
    for rank in range(2):
        s, e = ownership_range(N, rank, 2)
        cand = lat.neighbour_candidates(s, e, kernel.support_radius)
        rows = assemble_rows(kernel, None, s, x[s:e], x[cand], cand, N, lat.box,
                             own_volumes=V[s:e], source_volumes=V[cand])
        np.testing.assert_allclose(rows.null_weights, np.sqrt(V[s:e]))
        blocks.append(rows.to_scipy().toarray())
    S = np.vstack(blocks)
    np.testing.assert_allclose(S, S.T, atol=1e-14 * np.abs(S).max())
    np.testing.assert_allclose(np.linalg.eigvalsh(S), np.sort(np.linalg.eigvals(minus_L).real),
                               atol=1e-11 * np.abs(S).max())
    assert np.abs(S @ np.sqrt(V)).max() < 1e-12 * np.abs(S).max()


@pytest.mark.parametrize("dim,n,periodic,jitter,packing,kname,h", [c for c in CASES if c[0] > 1])
def test_truncated_rows_are_the_operator_of_the_pairs_within_the_radius(dim, n, periodic, jitter, packing, kname, h):
    """P_ρ: Eq. (2) over the pairs (and periodic images) with r < ρ, its diagonal minus its own
    off-diagonal sum; 0 ≤ P_ρ ≤ -L, and the rows of -L built beside it are unchanged."""
    lat = Lattice(dim, n, periodic=periodic, jitter=jitter, packing=packing, seed=3)
    kernel = make_kernel(kname, dim, h)
    rho = kernel.radius_keeping_moment(0.7)
    N = lat.n_particles
    x = lat.positions(np.arange(N))
    reference = dense_minus_laplacian(kernel, x, lat.volume, lat.box, radius=rho)
    full = dense_minus_laplacian(kernel, x, lat.volume, lat.box)
    blocks, full_blocks = [], []
    for s, e in (ownership_range(N, rank, 3) for rank in range(3)):
        cand = lat.neighbour_candidates(s, e, kernel.support_radius)
        rows = assemble_rows(kernel, lat.volume, s, x[s:e], lat.positions(cand), cand, N, lat.box,
                             truncation_radius=rho)
        blocks.append(rows.truncated.to_scipy().toarray())
        full_blocks.append(rows.to_scipy().toarray())
    P, A = np.vstack(blocks), np.vstack(full_blocks)
    scale = np.abs(full).max()
    np.testing.assert_allclose(A, full, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(P, reference, rtol=0, atol=1e-13 * scale)
    assert np.count_nonzero(P) < np.count_nonzero(A)
    assert np.abs(P.sum(1)).max() < 1e-13 * scale
    assert np.linalg.eigvalsh(P).min() > -1e-12 * scale
    assert np.linalg.eigvalsh(A - P).min() > -1e-12 * scale


def test_truncated_rows_with_per_particle_volumes_keep_the_null_vector():
    lat = Lattice(2, 7, periodic=True, jitter=0.2, seed=5)
    kernel = make_kernel("wendland-c2", 2, 1.5)
    rho = kernel.radius_keeping_moment(0.6)
    N = lat.n_particles
    x = lat.positions(np.arange(N))
    V = np.random.default_rng(1).uniform(0.75, 1.25, N)
    _, S_ref = dense_symmetrised(kernel, x, V, lat.box, radius=rho)
    _, S_full = dense_symmetrised(kernel, x, V, lat.box)
    blocks = []
    for rank in range(2):
        s, e = ownership_range(N, rank, 2)
        cand = lat.neighbour_candidates(s, e, kernel.support_radius)
        rows = assemble_rows(kernel, None, s, x[s:e], x[cand], cand, N, lat.box,
                             own_volumes=V[s:e], source_volumes=V[cand], truncation_radius=rho)
        blocks.append(rows.truncated.to_scipy().toarray())
    P = np.vstack(blocks)
    scale = np.abs(S_full).max()
    np.testing.assert_allclose(P, S_ref, rtol=0, atol=1e-13 * scale)
    assert np.abs(P @ np.sqrt(V)).max() < 1e-12 * scale
    assert np.linalg.eigvalsh(S_full - P).min() > -1e-12 * scale


def test_the_rows_diagonal_is_the_matrix_diagonal():
    lat = Lattice(2, 9, periodic=True, jitter=0.2, seed=4)
    kernel = make_kernel("wendland-c2", 2, 2.0)
    N = lat.n_particles
    s, e = ownership_range(N, 1, 3)
    cand = lat.neighbour_candidates(s, e, kernel.support_radius)
    rows = assemble_rows(kernel, lat.volume, s, lat.positions(np.arange(s, e)), lat.positions(cand), cand, N, lat.box)
    np.testing.assert_array_equal(rows.diagonal(), rows.to_scipy().toarray()[:, s:e].diagonal())


@pytest.mark.parametrize("walls,volumes", [(False, False), (True, False), (False, True)])
def test_the_diagonal_the_assembly_keeps_is_the_matrix_diagonal(walls, volumes):
    # -L and P_ρ, mirror walls (images summed into one column) and per-particle volumes: the
    # diagonal kept from the assembly is the one in the matrix, bit for bit
    from sph_slepc.operator.walls import image_walls

    lat = Lattice(2, 12, periodic=not walls, jitter=0.2, seed=5, wall_model="mirror" if walls else None,
                  wall_sides=("x-", "x+", "y-", "y+") if walls else ())
    kernel = make_kernel("wendland-c2", 2, 2.0)
    N = lat.n_particles
    s, e = ownership_range(N, 0, 2)
    cand = lat.neighbour_candidates(s, e, kernel.support_radius)
    extra = {}
    if volumes:
        v = np.random.default_rng(2).uniform(0.8, 1.2, N)
        extra = {"own_volumes": v[s:e], "source_volumes": v[cand]}
    rows = assemble_rows(kernel, lat.volume, s, lat.positions(np.arange(s, e)), lat.positions(cand), cand, N,
                         lat.box, truncation_radius=2.4, walls=image_walls(lat.walls), **extra)
    for r in (rows, rows.truncated):
        assert r.diagonal_values is not None
        np.testing.assert_array_equal(r.diagonal(), r.to_scipy().toarray()[:, s:e].diagonal())
