# A user's own particle set read through meshio (here a disordered periodic 20 x 20 set, see
# data/make_sample.py); the extreme eigenmodes go to a .vtu file for ParaView.
name: snapshot-2d
particles:
  kind: file
  path: data/disordered-2d-n20.vtu   # relative to this file
  dim: 2
  spacing: 1.0                       # δr: particle volume δr^2
  box: [20.0, 20.0]                  # periodic box; leave out for a free surface
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/snapshot-2d.h5
  eigenvectors: true
  plots: true
