# Tiny variant for tests and the demo: small images, fewer obstacles, short searches.
scenes:
  n_floating: [5, 6]
camera:
  width: 160
  height: 120
perception:
  n_points: 2500
  voxel_pitch: 0.06
