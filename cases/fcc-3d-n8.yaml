# Periodic face-centred cubic lattice, 8^3 cells (N = 2048), at the density of the cubic lattice.
name: fcc-3d-n8
particles:
  kind: lattice
  dim: 3
  n: 8
  spacing: 1.0
  periodic: true
  packing: fcc
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/fcc-3d-n8.h5
  plots: true
