"""The solve: from the rows of -L to certified eigenvalues.

Rooms:

* ``methods``          the eigensolver methods by name, their SLEPc options, and the policy that
                       picks them for a case (``auto``), plain Python;
* ``plan``             the plan of a run before any heavy work (stages, methods, memory, time;
                       ``--dry-run`` and the refusal of runs that cannot fit), plain Python;
* ``scaling_model``    what a run would cost on P ranks of a cluster (per-rank rates, a network's
                       α and β; ``--dry-run --ranks P``), plain Python;
* ``preconditioners``  the explicit SPD matrices M of the preconditioner study (NumPy/SciPy);
* ``memory``           giving freed memory back between stages;
* ``progress``         a progress line with the time left during long iterative solves;
* ``warm``             what a snapshot's run hands to the next of a series (``Carried``: the
                       eigenvectors as fields, their values and tolerances) and its mapping onto
                       the next snapshot's particles (by identity, else position), plain NumPy/SciPy;
* ``petsc/``           everything that touches PETSc/SLEPc: the matrix and its null space,
                       connected components, the eigensolvers (SLEPc, the project's Lanczos and
                       Davidson), the extremes with their error estimates, the full spectrum and
                       its density, the preconditioner study.

May import: ``sph_slepc.kernels``, ``sph_slepc.particles``, ``sph_slepc.operator``,
``sph_slepc.theory``.  Only ``petsc/`` imports petsc4py, slepc4py and mpi4py; ``methods``, ``plan``,
``scaling_model``, ``preconditioners``, ``memory``, ``progress`` and ``warm`` import without them.  Nothing
here reads a case file: it is given typed objects (``sph_slepc.config``).
"""
