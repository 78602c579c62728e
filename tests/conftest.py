"""Shared fixtures. The suite runs twice: ``pytest`` and ``mpiexec -n 2 python -m pytest``; a
test that builds distributed objects uses ``comm`` (COMM_WORLD) so it runs on every rank."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml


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


def dense_minus_laplacian(kernel, positions, volume, box=None) -> np.ndarray:
    """-L of Eqs. (1)-(2) by brute force over all pairs and all periodic images, independent of
    the package's neighbour search and assembly: the reference of the tests."""
    x = np.asarray(positions, dtype=float)
    n, dim = x.shape
    R = kernel.support_radius
    if box is None:
        shifts = np.zeros((1, dim))
    else:
        box = np.asarray(box, dtype=float)
        # positions lie in [0, L): |x_a - x_b + m L| < R needs |m| <= ceil(R / L)
        reach = [int(math.ceil(R / L)) for L in box]
        shifts = np.array(list(itertools.product(*[range(-m, m + 1) for m in reach]))) * box
    W = np.zeros((n, n))
    for s in shifts:
        d = x[:, None, :] - x[None, :, :] + s
        r = np.sqrt((d * d).sum(-1))
        w = np.where(r < R, -2.0 * volume * kernel.dw_over_r(r), 0.0)
        np.fill_diagonal(w, 0.0)  # a particle's own images cancel in -L
        W += w
    return np.diag(W.sum(1)) - W


def brute_force_case(case) -> np.ndarray:
    """The dense reference matrix of a validated case."""
    from sph_slepc.kernels import make_kernel

    p = case.particles
    kernel = make_kernel(case.kernel.name, p.dim, case.kernel.h_over_dr, p.spacing)
    return dense_minus_laplacian(kernel, p.positions(np.arange(p.n_particles)), p.volume, p.box)
