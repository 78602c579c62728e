"""Writes data/disordered-2d-n20.vtu: 400 particles of a periodic 20 x 20 lattice (δr = 1), each
moved uniformly within 0.3 δr (seed 11) and wrapped into the box [0, 20)^2.  It stands for a
user's own snapshot (any point file meshio reads works the same way)."""
import os

import meshio
import numpy as np

from sph_slepc.particles import Lattice

lattice = Lattice(dim=2, n=20, spacing=1.0, periodic=True, jitter=0.3, seed=11)
x = lattice.positions(np.arange(lattice.n_particles))
points = np.c_[x, np.zeros(len(x))]
here = os.path.dirname(os.path.abspath(__file__))
meshio.write_points_cells(os.path.join(here, "disordered-2d-n20.vtu"), points,
                          [("vertex", np.arange(len(x))[:, None])], binary=False)
