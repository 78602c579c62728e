# Consecutive outputs of a real Taylor–Green run made by PySPH (data/make_pysph_series.py) from a
# perturbed lattice: the run of taylor-green-sisph-2d-n101-steps.yaml (SISPH, 101 x 101 particles,
# Re = 100, dt = 0.05/41, to t = 0.1 L/U, an output at every step, steps 79 to 82 kept) with the
# example's --perturb 0.1 (each coordinate moved by a seeded uniform [0, 0.1) dx at t = 0), so
# that no symmetry of the flow's is left in the set: the warm starts' smoothly moving series
# without a plateau at the top of the spectrum (docs/performance.md, "Warm starts"). The run's own
# kernel, h and volumes m/ρ.
name: taylor-green-sisph-perturbed-2d-n101-steps
particles:
  kind: file
  path: ../data/series/taylor-green-sisph-perturbed-2d-n101-steps/*.hdf5
  dim: 2
  spacing: 0.009900990099009901    # δr = 1/101
  box: [1.0, 1.0]                  # PySPH's periodic domain
  volumes: m/rho
kernel:
  name: quintic-spline
  h_over_dr: 1.0
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/taylor-green-sisph-perturbed-2d-n101-steps.h5
