# Periodic hexagonal lattice, 20 x 20 rectangular two-particle cells (N = 800) at the number density of the square lattice; the box is 21.5 δr x 37.2 δr, so λ_min follows its longest side (Eq. (34)), and κ lies near that of a square lattice of that side.
name: hexagonal-2d-n20
particles:
  kind: lattice
  dim: 2
  n: 20
  spacing: 1.0
  periodic: true
  packing: hexagonal
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/hexagonal-2d-n20.h5
  plots: true
