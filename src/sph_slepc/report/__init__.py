"""Reports on results files (no PETSc): ``compare`` overlays several."""
