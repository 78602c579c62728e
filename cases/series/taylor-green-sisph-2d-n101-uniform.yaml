# A real Taylor–Green run, made by PySPH (data/make_pysph_series.py): pysph.examples.taylor_green
# with the SISPH scheme, 101 x 101 particles (the paper's §4.2 size) in the periodic [0, 1)², Re = 100
# (the example's default), dt = 0.05/41, to t = 0.5 L/U, kept every 0.1 (t = 0 included; the run wrote every 0.05).
# The run's own kernel and h: the quintic spline (support 3h), hdx = 1, so h = δr = 1/101 (the
# files' h array). Uniform volumes V = δr² (the paper's operator; cf. the m/ρ of taylor-green-sisph-2d-n101.yaml). The glob is the
# series; test a snapshot with a copy whose path names one file.
name: taylor-green-sisph-2d-n101-uniform
particles:
  kind: file
  path: ../data/series/taylor-green-sisph-2d-n101/*.hdf5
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
  file: results/taylor-green-sisph-2d-n101-uniform.h5
