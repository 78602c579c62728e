# Periodic 1-D chain of 100 particles, h/δr = 2.
name: cartesian-1d-n100
particles:
  kind: lattice
  dim: 1
  n: 100
  spacing: 1.0
  periodic: true
  jitter: 0.0
  seed: 0
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
theory: auto
output:
  file: results/cartesian-1d-n100.h5
  eigenvectors: false
  plots: true
