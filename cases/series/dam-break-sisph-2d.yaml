# A real 2-D dam break, made by PySPH (data/make_pysph_series.py): pysph.examples.dam_break_2d
# with the SISPH scheme, a 1 x 2 water column (2 278 particles, δr = 0.03) in a 4 x 4 tank of 4
# layers of boundary particles (1 660), to t = 2.5 s: the front's impact on the far wall (x = 4)
# near t = 0.6 s, the run-up and the plunging wave after it. The pressure solve as an ISPH code
# poses it: p = 0 on the free surface, found per snapshot by the divergence of position (Lee et al.
# 2008) with the boundary particles filling the supports near the walls (walls: extrapolated, the
# boundary array: the Shepard average of the fluid), so that the particles by the walls are not
# taken for the surface (docs/real-runs.md shows it). The run's kernel and h: the quintic spline,
# h = 1.3 δr = 0.039 (the files' h); each particle's own volume m/ρ.
name: dam-break-sisph-2d
particles:
  kind: file
  path: ../data/series/dam-break-sisph-2d/*.hdf5
  dim: 2
  spacing: 0.03
  volumes: m/rho
  array: fluid
  walls:
    model: extrapolated
    array: boundary
  free_surface: dirichlet
  surface_criterion: divergence
kernel:
  name: quintic-spline
  h_over_dr: 1.3
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/dam-break-sisph-2d.h5
