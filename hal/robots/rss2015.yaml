# The RSS 2015 Grand Challenge robot (Team 6 design document; figures from shared/reference/ROBOT.md).
# Frames: the robot frame has x forward, y left, origin at the centre of the square base, which is
# also the midpoint of the wheel axle; z is up from the floor. Angles in radians, lengths in metres.
name: rss2015
description: Square base with a 2-DOF arm and gripper, a hopper that stacks a 3x2 tower, four sonars, bumpers and an RGB-D camera.
capabilities: [drive, encoders, sonars, bumpers, camera, depth, arm, gripper, hopper]

footprint_side: 0.378
mass_kg: 6.0

drive:
  wheel_radius: 0.0628        # one odometry file uses 0.0625
  wheel_base: 0.430           # one odometry file uses 0.428
  ticks_per_rev: 131000       # 2000 counts x 65.5 gear ratio
  pwm_max: 255
  max_wheel_speed: 7.95       # rad/s at full PWM (about 0.5 m/s)
  deadband_pwm: 18            # below this the motors do not turn
  motor_time_constant_s: 0.12 # first-order lag from PWM to wheel speed
  traction_force_n: 30.0      # friction the wheels can push with before they slip
  speed_limit: 0.4            # m/s, the cap missions should respect

sonars:
  - {name: left_front, x: 0.10, y: 0.189, theta: 1.5708}
  - {name: left_rear, x: -0.10, y: 0.189, theta: 1.5708}
  - {name: front_left, x: 0.189, y: 0.08, theta: 0.0}
  - {name: front_right, x: 0.189, y: -0.08, theta: 0.0}
sonar:
  min_range: 0.15
  max_range: 6.0
  beam_width: 0.35            # full cone angle
  noise_sd: 0.01              # plus noise_rel of the range
  noise_rel: 0.01
  ranging_time_s: 0.07
  dropout: 0.01               # chance a reading is lost (NaN)

bumpers: [front_left, front_right, gripper]

camera:
  x: 0.12
  y: 0.0
  z: 0.32
  pitch: 0.30                 # tilted down
  hfov: 1.0123                # 58 deg
  vfov: 0.7854                # 45 deg
  width: 160
  height: 120
  depth_min: 0.8
  depth_max: 3.5
  depth_noise: 0.003          # metres at 1 m; grows with the square of the range
  pixel_noise: 3.0            # standard deviation, 0-255 scale

arm:
  shoulder_x: 0.17            # shoulder joint, robot frame
  shoulder_z: 0.20
  l1: 0.26                    # shoulder to elbow (teams give 0.25-0.27)
  l2: 0.15                    # elbow to gripper tip (teams give 0.12-0.18)
  max_rate: 3.0               # rad/s a servo turns at most
  # pulse width (us) to joint angle (rad), in the design document's convention: phi0 is link 1's
  # angle below the horizontal (towards the ground), phi1 link 2's further bend from link 1, and the
  # inverse kinematics' z is measured downwards from the shoulder. phi0 = -1.57 points straight up;
  # about -2.8 reaches back over the funnel.
  shoulder_table: [[550, -3.00], [1000, -2.10], [1500, -1.10], [2000, -0.10], [2400, 0.75]]
  elbow_table: [[575, 0.0], [1000, 0.70], [1500, 1.45], [2000, 2.20], [2250, 2.60]]
  gripper_open_us: 2000
  gripper_closed_us: 1650
  grip_zone: 0.035            # a block's centre must be this close to the tip, horizontally, as the gripper closes
  funnel_x: -0.02             # the funnel's mouth above the base, robot frame
  funnel_z: 0.42
  funnel_radius: 0.09

hopper:
  columns: 2
  column_height: 3
  x: -0.235                   # the columns' centre, behind the base (robot frame)
  column_spacing: 0.056
  flipper_a_us: 1200          # position A: the block falls to the right column
  flipper_b_us: 1800          # position B: the left column
  door_closed_us: 1000
  door_open_us: 2000
  flipper_delay_s: 2.0        # "a few seconds" after each release the flipper changes side

pid:
  heading: {kp: 2.0, ki: 0.0, kd: 0.1}
  distance: {kp: 0.8, ki: 0.0, kd: 0.0}
  wall: {kp: 2.5, ki: 0.0, kd: 0.4}
  servo: {kp: 0.004, ki: 0.0, kd: 0.0005}

vision:
  blur_kernel: 5              # Gaussian blur before thresholding
  min_area: 10                # pixels (at 160x120), below which a blob is noise
  block_radius: 0.025         # R in D = R / sin(c P)
  c_rad_per_px: 0.0044        # c in A = c P, calibrated on rendered frames (bench/vision.py prints the fit)
  max_block_height: 0.12      # a blob whose centre is higher than this is not a block (a marker ball)
  # OpenCV HSV thresholds (H 0-180, S and V 0-255): [low, high] pairs; red wraps round, so it has two.
  # Measured on real frames (../shared/reference/real-frames): painted blocks keep S above 100, except
  # green, whose paint is darker and less saturated (S 65-150), so its floor is lower.
  colours:
    red: [[[0, 100, 45], [7, 255, 255]], [[170, 100, 45], [180, 255, 255]]]
    orange: [[[9, 100, 45], [19, 255, 255]]]
    yellow: [[[22, 100, 45], [35, 255, 255]]]
    green: [[[45, 55, 35], [85, 255, 255]]]
    blue: [[[98, 100, 45], [128, 255, 255]]]
  decide_together: [[red, orange]]  # one mask; each blob takes the colour of most of its pixels
