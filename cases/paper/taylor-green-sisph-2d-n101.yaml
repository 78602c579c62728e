# §4.2 on a real ISPH set: PySPH's Taylor–Green run with its shifted incompressible scheme
# (SISPH, 101 × 101, Re = 100) at t = 0.5 (cases/data/series/taylor-green-sisph-2d-n101, made by
# cases/data/make_pysph_series.py; docs/real-runs.md), with the paper's operator: Wendland C2 at
# h/δr = 2 and the constant volume δr² (the run's own h = δr is not used: file_h: ignore).
name: taylor-green-sisph-2d-n101
particles:
  kind: file
  path: ../data/series/taylor-green-sisph-2d-n101/taylor_green_00410.hdf5
  dim: 2
  spacing: 0.009900990099009901    # δr = 1/101
  box: [1.0, 1.0]                  # PySPH's periodic domain
  volumes: uniform                 # the paper's V = δr²
  file_h: ignore
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: density
  tol: 1.0e-10
output:
  file: results/taylor-green-sisph-2d-n101.h5
