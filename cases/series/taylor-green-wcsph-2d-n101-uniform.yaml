# taylor-green-wcsph-2d-n101.yaml (PySPH's WCSPH Taylor–Green run, 101 x 101, Re = 100, to
# t = 0.5; data/make_pysph_series.py) with uniform volumes V = δr², as the paper takes them,
# instead of each particle's m/ρ. The run's quintic spline at h = δr = 1/101. The path is the
# series' glob: a single run needs a copy naming one file (benchmarks/real_runs.py). κ: 992.58
# at t = 0, 1 231 at t = 0.5 (docs/real-runs.md).
name: taylor-green-wcsph-2d-n101-uniform
particles:
  kind: file
  path: ../data/series/taylor-green-wcsph-2d-n101/*.hdf5
  dim: 2
  spacing: 0.009900990099009901    # δr = 1/101
  box: [1.0, 1.0]                  # PySPH's periodic domain
  volumes: uniform                # V = δr², as the paper takes it
kernel:
  name: quintic-spline
  h_over_dr: 1.0
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/taylor-green-wcsph-2d-n101-uniform.h5
