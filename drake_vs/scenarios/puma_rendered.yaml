# The default demo: the full loop through pixels.  A 640x480 camera on the Puma's flange
# (Drake RgbdSensor, VTK, rendered at 30 fps) sees a plate with four coloured dots; the
# FeatureExtractor finds and tracks them; IBVS commands the camera twist; Drake's
# differential IK turns it into joint rates within the limits; joint computed torque at
# 1 kHz drives the MultibodyPlant.
name: puma_rendered
description: >-
  Puma 560, camera 10 cm beyond the wrist centre; 15 cm square target 0.5 m in front of the
  camera at the ready pose [0, 45, -180, 0, 45, 0] deg; start from a view 0.62 m away,
  rotated 36 deg; rendered 640x480 camera at 30 fps, dots of radius 1 cm, depths from the
  depth image; lambda 0.5; 1 kHz computed-torque joint control.
camera:
  width: 640
  height: 480
  fx: 800.0
  fy: 800.0
target:
  points: [[-0.075, -0.075, 0.0], [0.075, -0.075, 0.0], [0.075, 0.075, 0.0], [-0.075, 0.075, 0.0]]
poses:
  X_CO_desired:
    translation: [0.0, 0.0, 0.5]
sensor:
  kind: rendered
  target_model: target_square_4dots
  latency: 0.001
  saved_frames: [0.0, 0.5, 1.0]
controller:
  gain: 0.5
  depth: current
  period: 0.03333333333333333
simulation:
  duration: 20.0
  # About 0.1 px at fx = 800: the measurement's resolution, not the model's.
  stop_tolerance: 2.0e-4
  integrator:
    # Explicit midpoint with one step per torque period: the torque is held over each
    # millisecond, so a fixed 1 ms step is accurate (omega_n h = 0.02) and 3x cheaper than RK3.
    integration_scheme: runge_kutta2
    max_step_size: 0.001
robot:
  model: puma560
  # Solved so that the camera starts at cMo = (0.04, -0.03, 0.62) m, theta-u (5, -8, 35) deg.
  q_initial_deg: [15.355, 53.493, -202.318, 28.529, 59.621, -49.585]
  mount: eye_in_hand
  X_EC:
    translation: [0.0, 0.0, 0.1]
    rotation: !Rpy {deg: [0.0, 0.0, -90.0]}
  X_WO:
    # The target faces the camera at the ready pose: X_WO = X_WC(ready) * (0, 0, 0.5).
    translation: [1.1963031485746156, -0.15005, 0.6574757323419131]
    rotation: !Rpy {deg: [-90.0, 0.0, -90.0]}
  # Discrete plant at the torque-loop period: enforces joint limits, and keeps the diagram
  # free of continuous state (fast; see drake_vs/loops/arm_parts.py).
  plant_time_step: 0.001
  control: resolved_rate
  torque_period: 0.001
  kp: 400.0
  kd: 40.0
