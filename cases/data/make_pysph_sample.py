"""Writes data/taylor-green-2d-n20.hdf5: a 20 x 20 Taylor–Green set (t = 0.2 L/U, δr = 0.05,
L = 1, as PySPH's taylor_green example sets its domain) in the layout of PySPH's HDF5 output
(``particles/fluid/arrays/{x, y, z, m, rho, h, u, v, tag}``, ``solver_data`` attributes t, dt,
count), with m = ρ0 δr² and ρ = ρ0 = 1000, so that V = m/ρ = δr².  It stands for a user's PySPH
snapshot; ``particles.volumes: m/rho`` takes each particle's own volume from such a file."""
import os

import h5py
import numpy as np

from sph_slepc.particles import TaylorGreenParticles

n, dr, rho0 = 20, 0.05, 1000.0
tg = TaylorGreenParticles(n=n, spacing=dr, time=0.2)
order = np.argsort(tg.source_index)  # back to the lattice order, as a code would number them
x = tg.positions(np.arange(tg.n_particles))[order]
k = 2.0 * np.pi / (n * dr)
props = {
    "x": x[:, 0], "y": x[:, 1], "z": np.zeros(len(x)),
    "u": np.sin(k * x[:, 0]) * np.cos(k * x[:, 1]), "v": -np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]),
    "m": np.full(len(x), rho0 * dr * dr), "rho": np.full(len(x), rho0), "h": np.full(len(x), 2.0 * dr),
    "tag": np.zeros(len(x)),
}
here = os.path.dirname(os.path.abspath(__file__))
with h5py.File(os.path.join(here, "taylor-green-2d-n20.hdf5"), "w") as f:
    solver = f.create_group("solver_data")
    solver.attrs["t"], solver.attrs["dt"], solver.attrs["count"] = 0.2, 1e-3, 200
    fluid = f.create_group("particles").create_group("fluid")
    fluid.create_group("constants")
    arrays = fluid.create_group("arrays")
    for name, data in props.items():
        d = arrays.create_dataset(name, data=data)
        d.attrs.update({"stored": True, "name": name, "type": "double", "default": 0.0, "stride": 1})
