# A free-surface benchmark set (docs/solvers.md §3): a 300² lattice, every particle displaced by up
# to 0.2 δr, its surface left free (Neumann), Wendland C2 at h/δr = 2, κ to a relative error of 1e-6.
name: free-surface-neumann-jittered-2d-n300
particles: {kind: lattice, dim: 2, n: 300, periodic: false, jitter: 0.2}
kernel: {name: wendland-c2, h_over_dr: 2.0}
solve: {tol: 1.0e-6}
output: {plots: false, report: false}
