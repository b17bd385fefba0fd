# Eye-in-hand IBVS on a Puma 560: a camera on the flange servos onto a 4-point target.
# The IBVS twist (30 fps camera) goes through Drake's differential IK (joint position and
# velocity limits) to a desired joint trajectory, tracked by Drake's inverse-dynamics
# controller in a 1 kHz torque loop on a MultibodyPlant.
name: puma_eye_in_hand
description: >-
  Puma 560, camera 10 cm beyond the wrist centre; 15 cm square target 0.5 m in front of the
  camera at the ready pose [0, 45, -180, 0, 45, 0] deg; start from a view 0.62 m away,
  rotated 36 deg; 30 fps, lambda 0.5, current depth; 1 kHz computed-torque joint control.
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
controller:
  gain: 0.5
  depth: current
  period: 0.03333333333333333
simulation:
  duration: 20.0
  stop_tolerance: 1.0e-4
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
