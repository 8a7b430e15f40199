# cdpr-servo configuration: every key, with its unit and default.
# Validated strictly: an unknown key, a wrong type, a value out of range or a missing required
# key is an error naming this file, the line and the key path (exit status 2).
# World frame (docs/ARCHITECTURE.md): millimetres, origin at the centre of the upper-left pulley landmark,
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
  min_landmark_px: 20            # smallest landmark side in the image, px, [4, 2000]
  max_landmark_px: 400           # largest landmark side in the image, px, >= min_landmark_px
  square_tolerance: 0.2          # a square's longest / shortest side is at most 1 + this, [0.01, 1]
  erode_iterations: 1            # 3x3 erosions of the binarised image in mode scale (starting method), [0, 5]
  edge_window_px: 2              # half width of the window centred on each edge whose area locates it, px, [1, 10]
  refine_luma: true              # also locate the sides on full-resolution luma and merge (JPEG chroma is coarse)
  tracking: true                 # search windows around the last positions; full frame when a landmark is lost
  tracking_margin_px: 40         # margin around a landmark's last bounding box for its window, px, [4, 500]
  # Tracking keeps the fixed landmarks' last full fit and checks it per frame (a few profiles per
  # side); it refits them when the check sees a corner move by more than fixed_moved_px (camera
  # bumped), px, [0.01, 10], and at least every fixed_refit_frames frames, [1, 100000] (1 = every frame).
  fixed_moved_px: 0.25
  fixed_refit_frames: 30

camera:
  # OpenCV YAML (camera_matrix, distortion_coefficients), relative to this file; "" = none.
  intrinsics_file: ""

motion:
  # Trajectory limits (cdpr board run, the control loop). World frame, mm and s.
  max_speed_mm_s: 100            # Cartesian speed limit along the path, mm/s, default 100
  max_accel_mm_s2: 500           # Cartesian acceleration limit (tangential + centripetal), mm/s^2, default 500
  max_cable_speed_mm_s: 150      # speed limit of every cable, mm/s, default 150
  # The Cartesian path executed between two segment ends (straight in cable space, targets on
  # the step grid) stays this close to the intended path, mm, default 0.05.
  deviation_tolerance_mm: 0.05
  # Longest planned duration of one G1 segment, s, default 0.02. Short segments keep the angle
  # between consecutive cable-space moves small, so grbl's junction-deviation limit ($11) does not
  # slow curves below the planned speed.
  max_segment_time_s: 0.02
  # Largest velocity-vector jump at a polyline corner, mm/s, default 2 (0 = stop at every corner).
  corner_speed_jump_mm_s: 2
  corner_stop_angle_deg: 45      # corners turning by this much or more always stop, deg, default 45
  feasibility_step_mm: 1         # spacing of the workspace/tension checks along a path, mm, default 1

calibration:
  # Geometry calibration (cdpr calibrate geometry / plan) and the gates a result must pass.
  mode: auto                     # auto | camera | steps_only; auto = camera when any sample has x_mm, y_mm
  camera_sigma_mm: 0.5           # 1-sigma of a camera position per axis, mm, when the CSV has no sigma columns
  cable_sigma_mm: 0.05           # 1-sigma of a cable length from the steps (slack, stretch), mm
  # How a cable's length from the steps relates to its span at the pose: rigid (equal, a two-sided
  # residual of cable_sigma_mm; right when the commanded lengths are consistent) or spring (one-sided
  # springs: slack carries nothing, taut stretches by tension / stiffness, the pose balances
  # robot.external_force_N; needs the camera). See config/sim.yaml and docs/results.md.
  cable_model: rigid
  cable_stiffness_N_per_mm: 500  # cable_model spring: stiffness of every cable, N/mm
  robust_loss_scale: 3.0         # Cauchy loss scale, in sigmas of the normalised residuals, [0.1, 1000]
  outlier_threshold_sigma: 5.0   # samples with a normalised residual above this are rejected (listed by row)
  fit_pulley_radius: false       # also estimate robot.pulley_radius_mm (needs pulley_radius_mm > 0)
  max_iterations: 200            # Levenberg-Marquardt iterations per solve stage
  min_samples: 20                # gate: samples kept after rejection
  min_spread_fraction: 0.5       # gate: kept poses span this fraction of the workspace width and height, [0, 1]
  max_rms_mm: 0.5                # gate: RMS of the kept residuals (cable and camera), mm
  max_residual_mm: 2.0           # gate: largest kept residual, mm (>= max_rms_mm)
  max_rejected_fraction: 0.25    # gate: at most this fraction of the samples rejected, [0, 1]
  plan_grid_mm: 20               # candidate grid spacing of `cdpr calibrate plan`, mm
  self_calibration: report       # the drift monitor's self-calibration: report (drift status only) | apply (at the next rest)

servo:
  # Camera-in-the-loop homing, visual path correction and the `calibrate` command (see
  # docs/configuration.md for the other keys and their defaults).
  # calibrate: > 0 also measures every pose with the lower cables paid out by this much, mm, so the
  # robot hangs on the upper two and the lower ones are known slack (exactly explained samples);
  # 0 = off (one sample per pose at the model's lengths).
  calibration_slack_mm: 0
  # With calibration_slack_mm: then winds the lower cables in by this much beyond the model, mm.
  calibration_pull_mm: 0

board:
  # The grbl 1.1 motion board (grbl, grblHAL, FluidNC) on a serial port: cdpr board, the daemon.
  # Serial device of the board (a pty path works too; `cdpr board --port` overrides); sim = the
  # simulated board on a pseudo-terminal, started by the daemon (the embedded default: with no
  # robot attached the whole loop runs). On a real robot: e.g. /dev/ttyACM0.
  port: sim
  baud: 115200                   # 9600 ... 2000000, default 115200
  status_poll_rate_hz: 10        # how often `?` is sent, Hz, [0.5, 200], default 10
  # The board must answer within this time (a `?` is always pending), else: fault, s, default 2.
  response_timeout_s: 2.0
  # Usable RX bytes for character counting; 0 = from `$I` [OPT:] (size - 1), 127 if not reported.
  rx_buffer_bytes: 0
  unlock_on_startup: false       # send `$X` when the board starts in alarm, default false
  axis_letters: XYZA             # board axis of cable 1..4, 4 distinct letters of XYZABCUVW
  # Expected $110-$113 (max rate, mm/min) and $120-$123 (acceleration, mm/s^2) per cable axis;
  # $100-$103 (steps/mm) come from drives:, $130-$133 from cable_max_mm - cable_min_mm. Keep
  # $110-$113 at or above motion.max_cable_speed_mm_s (150 mm/s = 9000 mm/min), or the board
  # runs slower than the plan. Default 9000.
  max_rate_mm_min: [9000, 9000, 9000, 9000]
  acceleration_mm_s2: [500, 500, 500, 500]
  reopen:                        # the daemon reopens a port that vanished with back-off (motion stays stopped):
    initial_s: 0.5               # first delay, s
    factor: 2                    # delay growth per failed attempt, [1, 100]
    max_s: 10                    # largest delay, s

control:
  loop_rate_hz: 500              # motion control loop rate (absolute clock_nanosleep), Hz, [1, 10000]
  max_queued_lines: 16           # G1 lines queued on the host ahead of the board's RX buffer, [1, 1024]
  # Cap on lines sent but not yet acknowledged; 0 = as many as the RX buffer holds. A small cap
  # keeps the latency from a command to the motion short.
  max_lines_in_flight: 0
  # Paced streaming: a line is sent at most this long before its planned start, s, [0, 60];
  # 0 = as fast as the board takes them. The board then runs at most this far behind the plan,
  # which is how long a visual correction takes to reach the motors. Default 0.25.
  stream_lead_s: 0.25

scan:
  # The profile scan on the robot (cdpr ctl scan PLAN.csv --out DIR): the head (line laser and
  # camera) rides on the effector, the object turns on a rotary axis of the same board.
  rotary_axis: B                 # grbl axis letter turning the object, deg: B, C, U, V or W (X Y Z A are the cables)
  capture: sim                   # head camera: sim (rendered, needs board.port: sim) | /dev/videoN | a folder of images
  rotary_feed_deg_min: 7200      # rotary moves' feed, deg/min, [1, 1000000]
  settle_s: 0.3                  # wait after the rotary axis stopped, before the grab, s, [0, 60]
  offset_frames: 5               # effector measurements averaged per section for its offset, [1, 1000]
  speed_mm_s: 20                 # gotos between sections, mm/s, [0.1, 10000]
  axis_point_mm: [420, 450]      # robot frame: the object's axis at section offset 0, mm
  axis_direction: [1, 0]         # robot frame: direction of increasing section offset
  head_offset_mm: [50, 0]        # the head's laser plane on the axis line, relative to the effector point, mm
  lateral_in_plane: [1, 0]       # laser-plane direction the head moves when the effector moves left of the axis
  sim_solid: connector           # capture sim: cylinder | connector
  sim_axis_mm: [0.4, -0.3]       # capture sim: the axis in the laser plane with the head on the axis line, mm

sim:
  # The simulator (cdpr sim controller, tests, sim mode).
  seed: 1                        # seed of the simulator's random choices (line noise), [0, 2^31)
  board:
    classic: false               # true: "Grbl 1.1h" (128-byte RX, 15 blocks, no sticky error); false: grblHAL
    rx_buffer_bytes: 0           # RX ring size reported in [OPT:] (usable = size - 1); 0 = 128 classic / 1024
    planner_blocks: 0            # planner size; 0 = 15 classic / 35 grblHAL
    preload_settings: true       # start with $100-$133 matching this config (false: factory 250 steps/mm)
    garbage_line_rate: 0         # probability per reply line of an extra line of noise bytes, [0, 1]
  true_geometry:
    # The hidden true robot the simulator plays; the nominal robot:/drives: above are what the
    # daemon believes. All zero = the nominal geometry.
    anchor_offsets_mm: [[0, 0], [0, 0], [0, 0], [0, 0]]   # added to robot.anchors_mm, mm, [-100, 100]
    effective_diameter_mm: [0, 0, 0, 0]                    # true winding diameters, mm; all 0 = nominal
    zero_length_error_mm: [0, 0, 0, 0]                     # added to the lengths at motor position 0, mm
    cable_stiffness_N_per_mm: 500                          # slack/stretch model, N/mm, default 500
  # Changes of the true robot over time (the drift monitor's test), seconds after the simulator
  # started: creep {cable, mm, at_s, duration_s}, slip {cable, mm, at_s}, drum {cable, percent, at_s},
  # anchor {anchor, mm: [x, y], at_s}; e.g. - {kind: slip, cable: 2, mm: 0.5, at_s: 120}
  faults: []
  camera:
    # The simulated webcam (capture.source sim): renders the TRUE effector pose as a 1920x1080
    # MJPEG frame (4:2:0) that the vision code measures like a real camera's.
    scene: clean                 # camera, placement and optics of a frame-set category: clean | noisy | distortion | tilt | distractors | dim | parallax
    jpeg_quality: 85             # JPEG quality, [1, 100]
    rate_hz: 15                  # frame rate, Hz, (0, 1000]
    latency_s: 0.0               # extra delay between exposure and delivery, s, [0, 10] (tests latency compensation)

lcm:
  # LCM provider URL. ttl=0 keeps the multicast traffic on this host. Overridden by a program's
  # --lcm-url option, then by the LCM_DEFAULT_URL environment variable. Providers: udpm, memq, file, tcpq.
  url: "udpm://239.255.76.67:7667?ttl=0"
  # CDPR_IMAGE: a downscaled JPEG (at most 640 px wide) of the latest measured frame for
  # `cdpr view`, per second, [0, 30]; 0 = off. Encoded on a low-priority thread, off the frame path.
  image_rate_hz: 5

capture:
  source: sim                    # where frames come from: sim (needs board.port: sim) | v4l2 | files
  device: /dev/video0            # V4L2 device (source v4l2)
  width_px: 1920                 # requested frame size, px, [16, 8192]; the driver may pick the nearest
  height_px: 1080
  fps: 30                        # requested frame rate (VIDIOC_S_PARM), Hz, [1, 1000]
  pixel_formats: [mjpeg, yuyv]   # V4L2 formats in order of preference: mjpeg, yuyv
  buffers: 6                     # pooled frames in flight between capture and vision, [3, 64]
  files:
    path: ""                     # source files: a directory (*.jpg, *.jpeg, *.png in name order) or one image, relative to this file
    rate_hz: 30                  # replay rate, Hz, [0, 1000]; 0 = as fast as vision takes them
    loop: true                   # start again after the last file
  reopen:                        # a camera that fails or disappears is reopened with back-off:
    initial_s: 0.5               # first delay, s
    factor: 2                    # delay growth per failed attempt, [1, 100]
    max_s: 10                    # largest delay, s
  frame_timeout_s: 2             # a camera silent this long counts as failed, s
  decode_windows: true           # MJPEG in tracking: decode only the MCUs under the landmarks' windows (whole frame when one is lost)
  controls: {}                   # source v4l2: camera controls set at every open, read back (name: value), e.g.
                                 # {focus_automatic_continuous: 0, focus_absolute: 30, auto_exposure: 1,
                                 #  exposure_time_absolute: 250, white_balance_automatic: 0}; names as v4l2-ctl -l

# Optional calibration result (cdpr calibrate geometry --out); its robot/drives values override
# the ones above. Relative to this file; "" = none.
calibration_file: ""
