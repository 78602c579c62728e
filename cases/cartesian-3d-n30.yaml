# Periodic 30^3 cubic lattice (N = 27 000, 251 non-zeros a row): extremes only; κ ∝ n² whatever d (Eq. (36)).
name: cartesian-3d-n30
particles:
  kind: lattice
  dim: 3
  n: 30
  spacing: 1.0
  periodic: true
  jitter: 0.0
  seed: 0
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: none
  tol: 1.0e-10
theory: auto
output:
  file: results/cartesian-3d-n30.h5
  eigenvectors: false
  plots: true
