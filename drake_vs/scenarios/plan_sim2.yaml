# Planning from demonstrations, seed 001 Simulation 2's shape (issue 10): five human-like
# demonstrations (minimum-jerk timing, random mid-course deviations, start/end offsets and
# durations) with pixel and pose noise, of the 6-point object turning 60 deg about the camera's
# y axis, in front of the Puma 560 eye-to-hand cell of puma_eye_to_hand.
#
#   drake-vs plan plan_sim2          # writes results/plan_sim2/plan/plan.{csv,json,png}
#   drake-vs simulate plan_sim2      # plans, then tracks the plan with IBVS and feed-forward
#                                    # (planning.track; tracking.png in the run folder)
#
# robot.q_initial_deg is the plan's first row and poses.X_CO_desired its last
# (tests/test_scenario_planning.py checks both against a fresh plan).
name: plan_sim2
description: >-
  Seed 001 Simulation 2's shape: plan from five noisy human-like synthetic demonstrations (6
  points, 60 deg about y) on the Puma 560 eye-to-hand cell; simulate plans and tracks the plan
  (IBVS with feed-forward, seed 001 section 6.5).
camera:
  width: 640
  height: 480
  fx: 800.0
  fy: 800.0
target:
  # 6 coplanar points, a 40 x 60 mm grid (drake_vs.planning.synthetic.SIX_POINTS).
  points: [[0.02, 0.03, 0.0], [-0.02, 0.03, 0.0], [0.02, 0.0, 0.0], [-0.02, 0.0, 0.0], [0.02, -0.03, 0.0],
           [-0.02, -0.03, 0.0]]
poses:
  # The plan's end pose (cMo): p_CO and theta-u of its last row.
  X_CO_desired:
    translation: [0.052642882, -0.040935954, 0.341317216]
    rotation: !AngleAxis {angle_deg: 179.45165537562903, axis: [-0.965830203, 0.001369098, 0.259172036]}
controller:
  # Tracking (planning.track: plan or reference) uses the depth mode and period, and the gain
  # schedule planning.tracking_gains / period instead of gain.  For the regulation run
  # (planning.track: none): the mean depth, as in plan_sim1 (where the current depth settles in
  # the planar object's mirror-tilt local minimum); it converges in about 18 s.
  gain: 0.5
  depth: mean
  period: 0.03333333333333333
simulation:
  duration: 30.0
  stop_tolerance: 1.0e-4
  integrator:
    integration_scheme: runge_kutta2
    max_step_size: 0.001
robot:
  model: puma560
  # The plan's start: the arm holding the object at the demonstrations' mean start pose.
  q_initial_deg: [-5.436079, 62.122626, -190.940184, -28.359215, 9.805336, 25.180072]
  mount: eye_to_hand
  X_WC:
    translation: [0.9963031485746157, -0.15005, 0.6574757323419131]
    rotation: !AngleAxis {angle_deg: 180.0, axis: [-1.0, 0.0, 1.0]}
  X_EO:
    translation: [0.0, 0.0, 0.1]
  plant_time_step: 0.001
  control: resolved_rate
  torque_period: 0.001
  kp: 400.0
  kd: 40.0
demonstrations:
  synthetic:
    # drake_vs.planning.simulation_2() (the object's points are target.points).
    num_demonstrations: 5
    frame_period: 0.03333333333333333
    durations: [2.4]
    duration_spread: 0.3
    start_translation: [-0.06, 0.05, 0.40]
    end_translation: [0.05, -0.04, 0.34]
    start_rpy_deg: [180.0, -30.0, 0.0]
    rotation_deg: 60.0
    rotation_axis_C: [0.0, 1.0, 0.0]
    offset_spread: 0.004
    via_spread: 0.012
    profile: minimum_jerk
    pixel_noise: 0.5
    position_noise: 0.0005
    rotation_noise_deg: 0.2
    seed: 2
    check_reachability: all
planning:
  # docs/planning.md: the field of view 10 px inside the image (I-3), the end-point velocity
  # limits (C-3), the arm's own joint limits (R-2); the other fields keep their defaults.
  image_margin_px: 10.0
  linear_velocity_limit: [0.2, 0.2, 0.2]
  angular_velocity_limit: [1.0, 1.0, 1.0]
  joint_limit_margin_deg: 0.0
  # Execution (seed 001 section 6.5): track the plan (reference: the raw Kalman reference, seed
  # Fig. 6.11; none: regulate to poses.X_CO_desired), lambda = 0.75 per control sample for the
  # first 4/5 of the plan and 0.1 after (the law's gains 22.5 and 3 /s at 30 fps).
  track: plan
  tracking_gains: [0.75, 0.1]
  tracking_switch_fraction: 0.8
