# Consecutive outputs of a real Taylor–Green run made by PySPH (data/make_pysph_series.py): the run
# of taylor-green-sisph-2d-n101.yaml (SISPH, 101 x 101 particles, Re = 100, dt = 0.05/41) to
# t = 0.1 L/U with an output at every step; its steps 79 to 82 kept (t = 0.0963 to 0.1). The
# particles move a small part of δr a step, the shifting scheme at work: the smoothly moving series
# on which the warm starts are measured (docs/performance.md, "Warm starts"). The run's own kernel,
# h and volumes m/ρ, as in taylor-green-sisph-2d-n101.yaml.
name: taylor-green-sisph-2d-n101-steps
particles:
  kind: file
  path: ../data/series/taylor-green-sisph-2d-n101-steps/*.hdf5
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
  file: results/taylor-green-sisph-2d-n101-steps.h5
