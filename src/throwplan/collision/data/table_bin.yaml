# Floor, a table beside the robot and an open bin (four walls) around the point [1, 1, -1].
schema_version: 1
name: table_bin
obstacles:
  - {name: floor, pose: {translation_m: [0.0, 0.0, -1.05]}, half_extents_m: [5.0, 5.0, 0.05]}
  - {name: table, pose: {translation_m: [0.0, -0.9, -0.3]}, half_extents_m: [0.4, 0.3, 0.02]}
  - {name: bin_wall_xm, pose: {translation_m: [0.85, 1.0, -0.9]}, half_extents_m: [0.005, 0.15, 0.1]}
  - {name: bin_wall_xp, pose: {translation_m: [1.15, 1.0, -0.9]}, half_extents_m: [0.005, 0.15, 0.1]}
  - {name: bin_wall_ym, pose: {translation_m: [1.0, 0.85, -0.9]}, half_extents_m: [0.15, 0.005, 0.1]}
  - {name: bin_wall_yp, pose: {translation_m: [1.0, 1.15, -0.9]}, half_extents_m: [0.15, 0.005, 0.1]}
