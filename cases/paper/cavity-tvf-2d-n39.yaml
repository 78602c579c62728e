# §4.2's lid-driven cavity on a real run: PySPH's cavity (TVF, 39 × 39, Re = 100) at its steady
# state t = 10 (cases/data/series/cavity-tvf-2d-n39; docs/real-runs.md), its fluid particles taken,
# as the paper's Fig. 8 takes its disordered sets, periodic in the unit box, with the paper's
# operator: Wendland C2 at h/δr = 2, V = δr² (the run's own h = δr is not used: file_h: ignore).
name: cavity-tvf-2d-n39
particles:
  kind: file
  path: ../data/series/cavity-tvf-2d-n39/cavity_17160.hdf5
  dim: 2
  spacing: 0.02564102564102564     # δr = 1/39
  box: [1.0, 1.0]
  volumes: uniform
  array: fluid
  file_h: ignore
kernel:
  name: wendland-c2
  h_over_dr: 2.0
solve:
  extremes: true
  spectrum: full
  tol: 1.0e-10
output:
  file: results/cavity-tvf-2d-n39.h5
