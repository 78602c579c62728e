# A free-surface benchmark set (docs/solvers.md §3): the perfect 300² lattice with p = 0 on its
# free surface (Dirichlet), Wendland C2 at h/δr = 2, κ to a relative error of 1e-6.
name: free-surface-dirichlet-2d-n300
particles: {kind: lattice, dim: 2, n: 300, periodic: false, free_surface: dirichlet}
kernel: {name: wendland-c2, h_over_dr: 2.0}
solve: {tol: 1.0e-6}
output: {plots: false, report: false}
