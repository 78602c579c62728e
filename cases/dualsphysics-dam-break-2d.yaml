# A DualSPHysics-shaped particle file read as it is: Part_0000.vtk, legacy VTK POLYDATA (BINARY,
# big-endian float32) as DualSPHysics' PartVTK writes it, a 2-D run in the x–z plane (the reader
# takes x and z: particles.axes auto), fields Idp, Vel, Rhop, Mass, Press, Type. Made from PySPH's
# SISPH dam break (data/series/dam-break-sisph-2d, t = 0: the water column before it falls) by
# data/make_pysph_series.py, not by DualSPHysics: its fluid only (2 278 particles), the paper's free
# surface all round (no wall particles; cf. cases/series/dam-break-sisph-2d.yaml). δr = 0.03, the
# run's quintic spline at h = 1.3 δr, each particle's volume Mass/Rhop.
name: dualsphysics-dam-break-2d
particles:
  kind: file
  path: data/series/dualsphysics-dam-break-2d/Part_0000.vtk
  dim: 2
  spacing: 0.03
  volumes: m/rho                   # Mass over Rhop
kernel:
  name: quintic-spline
  h_over_dr: 1.3
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/dualsphysics-dam-break-2d.h5
