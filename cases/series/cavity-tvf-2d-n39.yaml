# A real lid-driven cavity run, made by PySPH (data/make_pysph_series.py): pysph.examples.cavity
# (the transport-velocity formulation, TVF), 39 x 39 fluid particles, Re = 100, to the example's
# own t = 10 L/U, snapshots kept at t = 0, 2, 4, 8, 9, 10 (the steady state: PROVENANCE.json
# and docs/real-runs.md). Its own wall particles as cavity-extrapolated-2d.yaml takes them: the
# solid array (979 particles: 6 layers beyond x = 0 and y = 0, 5 beyond x = 1 and y = 1), whose
# pressure is the Shepard average of the fluid (Adami et al. 2012, as TVF imposes it). δr = 1/39,
# h = δr (hdx = 1), TVF's quintic spline; each particle's own volume m/ρ. Not symmetric: κ_eig
# and κ₂ = σ_max/σ_min.
name: cavity-tvf-2d-n39
particles:
  kind: file
  path: ../data/series/cavity-tvf-2d-n39/*.hdf5
  dim: 2
  spacing: 0.02564102564102564     # δr = 1/39
  box: [1.0, 1.0]                  # the cavity: the faces the solid particles stand for
  volumes: m/rho
  array: fluid
  walls:
    model: extrapolated
    array: solid
kernel:
  name: quintic-spline
  h_over_dr: 1.0
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/cavity-tvf-2d-n39.h5
