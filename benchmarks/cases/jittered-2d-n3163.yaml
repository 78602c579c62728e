# Ten million particles (docs/performance.md, "Ten million particles"): a periodic lattice, every particle displaced by up
# to 0.2 δr, Wendland C2 at h/δr = 2, κ to a relative error of 1e-6.
name: jittered-2d-n3163
particles: {kind: lattice, dim: 2, n: 3163, jitter: 0.2}
kernel: {name: wendland-c2, h_over_dr: 2.0}
solve: {tol: 1.0e-6}
output: {plots: false, report: false}
