"""The Python API (rooms: ``sets``, the particle sets, NumPy only; ``runs``, the run and its
``Result``), for notebooks and scripts: a particle set from NumPy arrays, a file or a
lattice, and a run on a given communicator, with typed results::

    import numpy as np
    import sph_slepc

    x = ...                                              # (N, 2) positions of your particles
    particles = sph_slepc.from_arrays(x, spacing=0.01, box=[1.0, 1.0], volumes=m / rho)
    result = sph_slepc.run(particles, kernel="wendland-c2", h_over_dr=2.0, tol=1e-8)
    result.condition_number, result.lambda_min.value, result.lambda_min.relative_error_estimate

A simulation's outputs, each solve started from the snapshot before's eigenvectors (the
``series`` command's runs)::

    results = sph_slepc.run_series(sph_slepc.from_arrays(x, spacing=0.01, identity=ids) for x, ids in outputs,
                                   tol=1e-8)
    [r.condition_number for r in results], [r.warm_started for r in results]

A run is the command line's: the arguments become a case (the keys of ``docs/case-file.md``),
validated by ``config.case_from_mapping`` as a case file is, and run by ``pipeline.run_case``
on ``comm`` (default ``COMM_SELF``; under mpiexec give ``MPI.COMM_WORLD``, collectively). Bad
input raises ``CaseError`` (a ValueError, the command line's one-line message); an eigensolver
that does not reach ``tol`` raises ``NotConvergedError``.

May import: every stage below ``studies`` (``config``, ``pipeline``, ``output``, ``particles``);
only ``runs`` touches PETSc (through ``pipeline``), when a run starts.
"""
from ..config import CaseError
from .runs import Eigenvalue, Result, make_case, run, run_series
from .sets import ParticleSpec, from_arrays, from_file, lattice

__all__ = ["ParticleSpec", "Eigenvalue", "Result", "from_arrays", "from_file", "lattice", "make_case", "run",
           "run_series", "CaseError"]
