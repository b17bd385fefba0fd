# Visual computed torque on the eye-in-hand task (seed section 7.4): the feature error obeys
# e'' + kd e' + kp e = 0 through qddot = J_s^+ (...) and tau = M(q) qddot + C qdot - g,
# so the arm's dynamics are in the loop instead of assumed away.  The law runs in the 1 kHz
# torque loop on features measured at that rate (an ideal high-rate camera).
name: puma_dynamic_vs
description: >-
  Puma 560, camera 10 cm beyond the wrist centre; 15 cm square target 0.5 m in front of the
  camera at the ready pose [0, 45, -180, 0, 45, 0] deg; start from a view 0.62 m away,
  rotated 36 deg; visual computed torque at 1 kHz with kp = 4 1/s^2, kd = 4 1/s (critically
  damped, 2 rad/s); log rows at 30 Hz.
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
  control: visual_computed_torque
  torque_period: 0.001
  feature_kp: 4.0
  feature_kd: 4.0
