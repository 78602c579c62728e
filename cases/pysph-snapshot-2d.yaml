# A PySPH snapshot read as it is (here a 20 x 20 Taylor–Green set at t = 0.2 in PySPH's HDF5
# layout, see data/make_pysph_sample.py): the particle array "fluid" (the only one), positions
# x, y, and each particle's own volume m/rho (all δr² in this file).
name: pysph-snapshot-2d
particles:
  kind: file
  path: data/taylor-green-2d-n20.hdf5   # relative to this file; .npz works the same way
  dim: 2
  spacing: 0.05                         # δr: h = (h/δr) δr
  box: [1.0, 1.0]                       # PySPH's periodic domain [0, 1)²
  volumes: m/rho
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/pysph-snapshot-2d.h5
  eigenvectors: false
  plots: true
