# A SPHinXsys-shaped particle file read as it is: a VTK XML PolyData body file as SPHinXsys'
# BodyStatesRecordingToVtp writes it (ascii; Position, SortedParticle_ID, OriginalParticle_ID,
# Density, Pressure, VolumetricMeasure, Velocity). Made from PySPH's SISPH dam break
# (data/series/dam-break-sisph-2d, t = 0: the water column before it falls) by
# data/make_pysph_series.py, not by SPHinXsys: its fluid only (2 278 particles), the paper's free
# surface all round (no wall particles). δr = 0.03, the run's quintic spline at h = 1.3 δr, each
# particle's volume the file's VolumetricMeasure (m/ρ).
name: sphinxsys-dam-break-2d
particles:
  kind: file
  path: data/series/sphinxsys-dam-break-2d/SPHBody_WaterBody_0000000000.vtp
  dim: 2
  spacing: 0.03
  volumes: VolumetricMeasure
kernel:
  name: quintic-spline
  h_over_dr: 1.3
solve:
  extremes: true
  tol: 1.0e-10
output:
  file: results/sphinxsys-dam-break-2d.h5
