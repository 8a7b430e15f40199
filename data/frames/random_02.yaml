# cdpr config of random_02.jpg (random scene, condition dim_gradient, seed 5002) in this folder (written by cdpr sim record-frames).
# Same schema as config/default.yaml, which documents every key.
robot:
  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]
  platform_offsets_mm: [[0, 0], [0, 0], [0, 0], [0, 0]]
  pulley_radius_mm: 0
  home_mm: [470, 450]
drives:
  full_steps_per_rev: 200
  microsteps: 16
  gear_ratio: 10
  drum_diameter_mm: 63.5
  cable_diameter_mm: 6.0
vision:
  excess_red_threshold: 20
  measurement: auto
  effector: {size_mm: 111}
  effector_plane_offset_mm: 0
  fixed_landmarks:
    - {name: pulley_ul, size_mm: 80, center_mm: [0, 0]}
    - {name: pulley_ur, size_mm: 80, center_mm: [940, 0]}
camera:
  intrinsics_file: ""
