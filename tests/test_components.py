"""Connected components of the neighbour graph from the split rows (``petsc/components.py``),
against SciPy on the whole graph, on sets whose components are split across the ranks."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as scipy_components

from sph_slepc.kernels import make_kernel
from sph_slepc.operator.laplacian import assemble_rows
from sph_slepc.particles import ownership_range


def _labels_by_smallest_row(labels: np.ndarray) -> np.ndarray:
    _, first = np.unique(labels, return_index=True)
    renumber = np.empty(len(first), dtype=np.int64)
    renumber[labels[np.sort(first)]] = np.arange(len(first))
    return renumber[labels]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_components_match_scipy_when_they_cross_the_ranks(comm, seed):
    """1-D chains (spacing 3 within the support R = 4) and lone particles, the rows shuffled so
    that a rank holds every other particle of a chain: its own pieces join only through the other
    rank's rows.  The labels are numbered by each component's smallest row, on any number of ranks."""
    from sph_slepc.solve.petsc.components import connected_components

    kernel = make_kernel("wendland-c2", 1, 2.0)
    assert kernel.support_radius == pytest.approx(4.0)
    rng = np.random.default_rng(seed)
    chains = [np.arange(k) * 3.0 + start for k, start in ((9, 0.0), (1, 100.0), (4, 200.0), (1, 300.0), (6, 400.0))]
    x = np.concatenate(chains)
    x = x[rng.permutation(len(x))][:, None]
    n = len(x)
    start, end = ownership_range(n, comm.rank, comm.size)
    rows = assemble_rows(kernel, 1.0, start, x[start:end], x, np.arange(n), n)
    n_components, labels = connected_components(rows, comm)

    pairs = np.abs(x - x.T) < kernel.support_radius
    expected_n, expected = scipy_components(sp.csr_matrix(pairs), directed=False)
    assert n_components == expected_n == len(chains)
    np.testing.assert_array_equal(labels, _labels_by_smallest_row(expected)[start:end])


def _run_ten_by_ten_and(extra, tmp_path, comm, capsys, write_case):
    """(the positions, what the run printed) of a 10 × 10 free-surface set (δr = 1) and the particles
    ``extra``, read from a CSV file, with the full spectrum asked."""
    from sph_slepc.config import check_particles, load_case
    from sph_slepc.pipeline import run_case

    cells = np.stack(np.meshgrid(np.arange(10), np.arange(10), indexing="ij"), -1).reshape(-1, 2) + 0.5
    x = np.concatenate([cells, extra])
    path = tmp_path / "set.csv"
    np.savetxt(path, x, delimiter=",", header="x,y", comments="")
    case = load_case(write_case({"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0},
                                 "solve": {"extremes": False, "spectrum": "full"},
                                 "output": {"file": str(tmp_path / "r.h5"), "plots": False}}))
    check_particles(case)
    capsys.readouterr()
    run_case(case, comm)
    return x, capsys.readouterr().out


def test_a_nearly_detached_particle_is_named_with_the_bounds_of_its_diagonal(tmp_path, comm, capsys, write_case):
    """A 10 × 10 free-surface set and one particle held by a single pair just inside the support:
    the run names it, and λ_min ≤ D_a/(1 − 1/N), κ ≥ max D (1 − 1/N)/D_a hold against a dense
    eigensolve of the same set (the test's own −L)."""
    import re

    from sph_slepc.kernels import make_kernel
    from sph_slepc.operator.reference import dense_minus_laplacian

    kernel = make_kernel("wendland-c2", 2, 2.0, 1.0)
    stray = np.array([[0.5 - (kernel.support_radius - 0.02), 0.5]])  # only (0.5, 0.5) within its support
    x, said = _run_ten_by_ten_and(stray, tmp_path, comm, capsys, write_case)
    dense = np.linalg.eigvalsh(dense_minus_laplacian(kernel, x, 1.0))
    diagonal = np.diag(dense_minus_laplacian(kernel, x, 1.0))
    assert diagonal.argmin() == len(x) - 1 and diagonal.max() / diagonal.min() > 1e4
    if comm.rank != 0:
        return
    line = next(s for s in said.splitlines() if "nearly detached" in s)
    assert f"(at {stray[0, 0]:.6g}, 0.5)" in line
    bound, kappa_low = (float(v) for v in re.search(r"λ_min ≤ (\S+) and κ ≥ (\S+) from", line).groups())
    assert bound == pytest.approx(diagonal.min() / (1 - 1 / len(x)), rel=1e-2)  # printed to 3 digits
    assert dense[1] <= bound * (1 + 1e-2) and dense[-1] / dense[1] >= kappa_low * (1 - 1e-2)


def test_a_regular_set_has_no_detached_particle(tmp_path, comm, capsys, write_case):
    from sph_slepc.config import load_case
    from sph_slepc.pipeline import run_case

    case = load_case(write_case({"particles": {"kind": "lattice", "dim": 2, "n": 12, "periodic": False, "jitter": 0.3},
                                 "output": {"file": str(tmp_path / "r.h5"), "plots": False}}))
    capsys.readouterr()
    run_case(case, comm)
    assert "nearly detached" not in capsys.readouterr().out


def test_a_nearly_detached_group_is_named_with_the_rayleigh_quotient_of_its_indicator(tmp_path, comm, capsys,
                                                                                       write_case):
    """A 10 × 10 free-surface set and a droplet of three particles, one of them held by a single pair
    just inside the support: no diagonal is small (the droplet's own pairs are strong), but the
    droplet's indicator x = 1_G − (3/N) 1 gives λ_min ≤ xᵀAx/xᵀx, which the run prints; checked
    against the test's own −L and a dense eigensolve, on 1 and 2 ranks."""
    import re

    from sph_slepc.kernels import make_kernel
    from sph_slepc.operator.reference import dense_minus_laplacian

    kernel = make_kernel("wendland-c2", 2, 2.0, 1.0)
    edge = 0.5 - (kernel.support_radius - 0.02)  # only (0.5, 0.5) within its support
    droplet = np.array([[edge, 0.5], [edge - 1.0, 0.5], [edge - 1.0, -0.5]])
    x, said = _run_ten_by_ten_and(droplet, tmp_path, comm, capsys, write_case)
    cells = x[:100]
    a = dense_minus_laplacian(kernel, x, 1.0)
    dense = np.linalg.eigvalsh(a)
    indicator = np.zeros(len(x))
    indicator[len(cells):] = 1.0
    indicator -= indicator.mean()
    quotient = indicator @ a @ indicator / (indicator @ indicator)
    diagonal = np.diag(a)
    assert diagonal.max() / diagonal.min() < 1e4  # no single row says it
    assert dense[1] <= quotient and diagonal.max() / quotient > 1e4
    if comm.rank != 0:
        return
    line = next(s for s in said.splitlines() if "nearly detached" in s)
    assert "a group of 3 particles" in line
    centre = droplet.mean(axis=0)
    assert f"around ({centre[0]:.6g}, {centre[1]:.6g})" in line
    bound, kappa_low = (float(v) for v in re.search(r"λ_min ≤ (\S+) and κ ≥ (\S+) from", line).groups())
    assert bound == pytest.approx(quotient, rel=1e-2)  # printed to 3 digits
    assert dense[1] <= bound * (1 + 1e-2) and dense[-1] / dense[1] >= kappa_low * (1 - 1e-2)


def test_strong_part_keeps_the_diagonal_and_the_entries_above_the_threshold(comm):
    """``LocalRows.strong_part`` against SciPy's own filtering of the same rows."""
    from sph_slepc.operator.laplacian import LocalRows

    rng = np.random.default_rng(3)
    n = 30
    dense = rng.normal(size=(n, n)) * (rng.random((n, n)) < 0.3)
    dense = dense + dense.T + np.diag(np.full(n, 0.01))
    start, end = ownership_range(n, comm.rank, comm.size)
    rows = LocalRows.from_scipy(sp.csr_matrix(dense[start:end]), start)
    kept = rows.strong_part(1.0).to_scipy().toarray()
    expected = np.where(np.abs(dense[start:end]) >= 1.0, dense[start:end], 0.0)
    expected[np.arange(end - start), np.arange(start, end)] = dense[np.arange(start, end), np.arange(start, end)]
    np.testing.assert_array_equal(kept, expected)


def test_a_droplet_across_a_periodic_boundary_is_placed_by_minimum_images(tmp_path, comm, capsys, write_case):
    """A 10 × 10 block in a periodic 30 × 30 box and a droplet of three particles in a row across
    x = 0 (one held by a single pair to the block): its centre is the minimum-image mean, x = 0.52,
    not the plain mean of the stored coordinates (10.5), and the bound is its indicator's quotient."""
    import re

    from sph_slepc.config import load_case
    from sph_slepc.kernels import make_kernel
    from sph_slepc.operator.reference import dense_minus_laplacian
    from sph_slepc.pipeline import run_case

    kernel = make_kernel("wendland-c2", 2, 2.0, 1.0)
    side = 30.0
    cells = np.stack(np.meshgrid(np.arange(10), np.arange(10), indexing="ij"), -1).reshape(-1, 2) + [5.5, 0.5]
    link = 5.5 - (kernel.support_radius - 0.02)  # only (5.5, 0.5) within its support
    droplet = np.array([[link, 0.5], [link - 1.0, 0.5], [link - 2.0 + side, 0.5]])
    x = np.concatenate([cells, droplet])
    path = tmp_path / "periodic.csv"
    np.savetxt(path, x, delimiter=",", header="x,y", comments="")
    case = load_case(write_case({"particles": {"kind": "file", "path": str(path), "dim": 2, "spacing": 1.0,
                                               "box": [side, side]},
                                 "solve": {"extremes": False, "spectrum": "full"},
                                 "output": {"file": str(tmp_path / "r.h5"), "plots": False}}))
    capsys.readouterr()
    run_case(case, comm)
    said = capsys.readouterr().out
    a = dense_minus_laplacian(kernel, x, 1.0, box=np.array([side, side]))
    indicator = np.zeros(len(x))
    indicator[len(cells):] = 1.0
    indicator -= indicator.mean()
    quotient = indicator @ a @ indicator / (indicator @ indicator)
    if comm.rank != 0:
        return
    line = next(s for s in said.splitlines() if "nearly detached" in s)
    assert "a group of 3 particles" in line and f"around ({link - 1.0:.6g}, 0.5), all within 1 δr" in line
    bound = float(re.search(r"λ_min ≤ (\S+) and", line).group(1))
    assert bound == pytest.approx(quotient, rel=1e-2)
