# A free-surface benchmark set (docs/solvers.md §3): a 40³ lattice jittered by up to 0.2 δr, p = 0 on
# its free surface (Dirichlet), Wendland C2 at h/δr = 2, κ to a relative error of 1e-6.
name: free-surface-dirichlet-jittered-3d-n40
particles: {kind: lattice, dim: 3, n: 40, periodic: false, free_surface: dirichlet, jitter: 0.2}
kernel: {name: wendland-c2, h_over_dr: 2.0}
solve: {tol: 1.0e-6}
output: {plots: false, report: false}
