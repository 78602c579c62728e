# Periodic body-centred cubic lattice, 10^3 cells (N = 2000), at the density of the cubic lattice.
name: bcc-3d-n10
particles:
  kind: lattice
  dim: 3
  n: 10
  spacing: 1.0
  periodic: true
  packing: bcc
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/bcc-3d-n10.h5
  plots: true
