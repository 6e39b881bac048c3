# cfplan default settings (the paper's where it gives them). Every key is optional: a key
# left out takes the built-in default in cfplan/config.py; an unknown key is an error.
scenes:
  n_floating: [5, 10]          # floating cuboids/spheres/cylinders per scene (paper: 5-10)
  goal_clearance: 0.1          # m, goal to every obstacle surface
  goal_min_distance: 0.35      # m, straight-line start-to-goal distance at least
camera:
  width: 640                   # prior implementation: 640 x 480, 60 deg field of view
  height: 480
  fov_deg: 60.0
perception:
  n_points: 2500               # network input (paper)
  voxel_radius: 0.03           # m, spherical voxel radius (paper: 3 cm)
  voxel_pitch: 0.04            # m, occupancy grid pitch
