# The alternate mechanical design: no arm, no hopper; blocks slide under the base into a walled
# channel, and lifting the rear wall while driving forward leaves a one-block-high wall behind.
name: drive_over
description: The rss2015 base without arm and hopper; collects blocks by driving over them into a walled channel.
capabilities: [drive, encoders, sonars, bumpers, camera, depth, drive_over]

footprint_side: 0.378
mass_kg: 5.0

drive:
  wheel_radius: 0.0628
  wheel_base: 0.430
  ticks_per_rev: 131000
  pwm_max: 255
  max_wheel_speed: 7.95
  deadband_pwm: 18
  motor_time_constant_s: 0.12
  traction_force_n: 30.0
  speed_limit: 0.4

sonars:
  - {name: left_front, x: 0.10, y: 0.189, theta: 1.5708}
  - {name: left_rear, x: -0.10, y: 0.189, theta: 1.5708}
  - {name: front_left, x: 0.189, y: 0.08, theta: 0.0}
  - {name: front_right, x: 0.189, y: -0.08, theta: 0.0}
sonar:
  min_range: 0.15
  max_range: 6.0
  beam_width: 0.35
  noise_sd: 0.01
  noise_rel: 0.01
  ranging_time_s: 0.07
  dropout: 0.01

bumpers: [front_left, front_right]

camera:
  x: 0.12
  y: 0.0
  z: 0.32
  pitch: 0.30
  hfov: 1.0123
  vfov: 0.7854
  width: 160
  height: 120
  depth_min: 0.8
  depth_max: 3.5
  depth_noise: 0.003
  pixel_noise: 3.0

channel:
  width: 0.09                 # the gap between the skirts that blocks slide into
  capacity: 8
  rear_wall_closed_us: 1000
  rear_wall_open_us: 2000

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
  # OpenCV HSV thresholds (H 0-180, S and V 0-255): [low, high] pairs; red wraps round, so it has two
  colours:
    red: [[[0, 110, 45], [7, 255, 255]], [[170, 110, 45], [180, 255, 255]]]
    orange: [[[9, 110, 45], [19, 255, 255]]]
    yellow: [[[22, 110, 45], [35, 255, 255]]]
    green: [[[48, 110, 45], [82, 255, 255]]]
    blue: [[[98, 110, 45], [128, 255, 255]]]
