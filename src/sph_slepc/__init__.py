"""sph_slepc: spectrum and condition number of the SPH Laplacian with PETSc/SLEPc.

The numerics (``kernels``, ``particles``, ``neighbours``, ``laplacian``, ``theory``) are plain
NumPy/SciPy and import without PETSc or MPI; the distributed parts live in ``sph_slepc.petsc``
and ``sph_slepc.pipeline``.
"""
__version__ = "0.1.0"
