"""sph_slepc: spectrum and condition number of the SPH Laplacian with PETSc/SLEPc.

The package is laid out by stage (docs/architecture.md): ``arguments`` and ``runtime`` (leaves),
``kernels``, ``particles``, ``operator``, ``theory``, ``solve``, ``output``, ``config``,
``pipeline``, ``api``, ``studies``, ``cli``; each may import only those before it.  The Python API
(``from sph_slepc import from_arrays, from_file, lattice, run, run_series``) is ``api``, loaded on first use.  The numerics
(``kernels``, ``particles``, ``operator``, ``theory``, ``solve.methods``/``plan``/
``preconditioners``/``memory``, ``output``, ``config``) import without PETSc or MPI; the
distributed parts live in ``sph_slepc.solve.petsc``, ``sph_slepc.pipeline``, ``sph_slepc.cli``
and the studies.
"""
__version__ = "0.1.0"

#: The Python API (``sph_slepc.api``), imported on first use so that ``import sph_slepc`` and the
#: numerics stay free of PETSc and MPI.
_API = ("from_arrays", "from_file", "lattice", "run", "run_series", "make_case", "Result", "Eigenvalue", "ParticleSpec",
        "CaseError")


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    if name == "NotConvergedError":
        from .solve.petsc.eigen import NotConvergedError

        return NotConvergedError
    raise AttributeError(f"module 'sph_slepc' has no attribute {name!r}")


__all__ = [*_API, "NotConvergedError", "__version__"]
