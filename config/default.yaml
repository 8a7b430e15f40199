# cdpr-servo configuration: every key, with its unit and default.
# Validated strictly: an unknown key, a wrong type, a value out of range or a missing required
# key is an error naming this file, the line and the key path (exit status 2).
# World frame (DESIGN.md): millimetres, origin at the centre of the upper-left pulley landmark,
# +x toward the upper-right pulley, +y down, +z away from the camera.

robot:
  # Cable exit points (pulley centres when pulley_radius_mm > 0), mm. Required.
  # Listed around the frame: upper-left, upper-right, lower-right, lower-left; cable i drives axis i.
  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]
  # Cable attachment points relative to the effector point, mm. All zero = point-to-point model.
  platform_offsets_mm: [[0, 0], [0, 0], [0, 0], [0, 0]]
  # Pulley radius, mm, [0, 500]. 0 = point-to-point model; > 0: cable leaves the pulley tangentially.
  pulley_radius_mm: 0
  # Pulley model only: direction (deg, world frame, +y down) from each pulley toward where its
  # cable comes from. Default: horizontally outward, [180, 0, 0, 180].
  pulley_inlet_deg: [180, 0, 0, 180]
  # Home pose, mm. Default: x = half the upper pulley spacing, y = half the frame height.
  home_mm: [470, 450]
  # Poses closer than this to the anchor polygon's edges are refused, mm, default 60.
  workspace_margin_mm: 60
  # Cable length limits, mm, defaults 100 and 2000.
  cable_min_mm: 100
  cable_max_mm: 2000
  # External force on the platform, N (platform weight for a vertical robot: +y is down).
  external_force_N: [0, 9.81]
  # Cable tension limits, N, defaults 5 and 300.
  tension_min_N: 5
  tension_max_N: 300

drives:
  full_steps_per_rev: 200        # steps per motor revolution, default 200 (1.8 deg NEMA 23)
  microsteps: 16                 # driver microstepping, [1, 256], default 16
  gear_ratio: 10                 # motor turns per drum turn, default 10
  drum_diameter_mm: 63.5         # bare drum, mm
  cable_diameter_mm: 6.0         # mm
  # Winding diameter per drum, mm; default drum + cable. A calibrated parameter.
  effective_diameter_mm: [69.5, 69.5, 69.5, 69.5]
  # Cable lengths at motor position 0, mm; null = the lengths at home (board powered up at home).
  length_at_zero_steps_mm: null
  # +1: positive steps pay cable out; -1: positive steps wind cable in.
  direction: [1, 1, 1, 1]

vision:
  excess_red_threshold: 38       # binarisation threshold on 0.701R - 0.587G - 0.114B, [1, 255]
  measurement: auto              # scale | similarity | homography | pose | auto
  effector: {size_mm: 111}       # side of the effector's red square, mm
  effector_plane_offset_mm: 0    # z of the effector landmark plane, mm; negative = toward the camera
  fixed_landmarks:               # red squares fixed to the frame, centres in the world frame
    - {name: pulley_ul, size_mm: 80, center_mm: [0, 0]}
    - {name: pulley_ur, size_mm: 80, center_mm: [940, 0]}

camera:
  # OpenCV YAML (camera_matrix, distortion_coefficients), relative to this file; "" = none.
  intrinsics_file: ""

# Optional calibration result (cdpr calibrate geometry --out); its robot/drives values override
# the ones above. Relative to this file; "" = none.
calibration_file: ""
