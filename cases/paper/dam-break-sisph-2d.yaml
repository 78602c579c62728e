# The conclusion's open point, a realistic flow with a moving free surface: PySPH's 2-D dam break
# (SISPH) from t = 0 to 2.5 s, 11 snapshots (cases/data/series/dam-break-sisph-2d;
# docs/real-runs.md), a series: p = 0 on the free surface found in every snapshot (divergence),
# the tank's boundary particles as extrapolated walls, the run's own kernel, h and volumes.
name: dam-break-sisph-2d
particles:
  kind: file
  path: ../data/series/dam-break-sisph-2d/*.hdf5
  dim: 2
  spacing: 0.03
  volumes: m/rho
  array: fluid
  walls:
    model: extrapolated
    array: boundary
  free_surface: dirichlet
  surface_criterion: divergence
kernel:
  name: quintic-spline
  h_over_dr: 1.3
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/dam-break-sisph-2d.h5
