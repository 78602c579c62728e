# A real Taylor–Green run made by PySPH (data/make_pysph_series.py): pysph.examples.taylor_green,
# the SISPH scheme, 101 x 101 particles (the paper's §4.2 size) in the periodic [0, 1)², Re = 100
# (the example's default), dt = 0.05/41, to t = 0.5 L/U; kept every 0.1 (t = 0 included; the run
# wrote every 0.05). The run's own kernel and h: the quintic spline (support 3h) at hdx = 1, h = δr
# = 1/101 (the files' h). Each particle's own volume m/ρ (m = ρ0 δr², ρ the scheme's summation
# density). The path is the series' glob: a single run needs a copy naming one file
# (benchmarks/real_runs.py). κ: 992.58 at t = 0 (the lattice), 1 486 at t = 0.2, 1 012 at t = 0.5
# (docs/real-runs.md).
name: taylor-green-sisph-2d-n101
particles:
  kind: file
  path: ../data/series/taylor-green-sisph-2d-n101/*.hdf5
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
  file: results/taylor-green-sisph-2d-n101.h5
