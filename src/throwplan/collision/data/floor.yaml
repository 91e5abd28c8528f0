# The default scene: a floor whose top is at z = -1 m in the base frame, the height of the
# paper's target [1, 1, -1] m (the robot stands on its support on this floor).
schema_version: 1
name: floor
obstacles:
  - {name: floor, pose: {translation_m: [0.0, 0.0, -1.05]}, half_extents_m: [5.0, 5.0, 0.05]}
