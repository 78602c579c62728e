# A real Taylor–Green run made by PySPH (data/make_pysph_series.py): pysph.examples.taylor_green,
# the WCSPH scheme (weakly compressible, no shifting: for contrast with SISPH), 101 x 101
# particles in the periodic [0, 1)², Re = 100, dt = 0.05/223, to t = 0.5 L/U; kept at t = 0,
# 0.1, 0.3, 0.5 (of its outputs every 0.1). Its flow decays too fast (kinetic energy 0.15 of the
# exact at t = 0.5). The run's quintic spline at hdx = 1, h = δr = 1/101; each particle's own
# volume m/ρ. The path is the series' glob: a single run needs a copy naming one file
# (benchmarks/real_runs.py). κ: 992.58 at t = 0, 1 231 at t = 0.5 (docs/real-runs.md).
name: taylor-green-wcsph-2d-n101
particles:
  kind: file
  path: ../data/series/taylor-green-wcsph-2d-n101/*.hdf5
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
  file: results/taylor-green-wcsph-2d-n101.h5
