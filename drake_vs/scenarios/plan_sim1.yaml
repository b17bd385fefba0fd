# Planning from demonstrations, seed 001 Simulation 1 (issue 10): three constant-velocity
# demonstrations of a 6-point object turning 60 deg about the camera's y axis, in front of the
# Puma 560 eye-to-hand cell of puma_eye_to_hand (the same camera and grasp).  Two of them, and
# their mean, end above the image's 10-px margin: the plan must not.
#
#   drake-vs plan plan_sim1          # writes results/plan_sim1/plan/plan.{csv,json,png}
#   drake-vs simulate plan_sim1      # plans, then tracks the plan with IBVS and feed-forward
#                                    # (planning.track; tracking.png in the run folder)
#
# robot.q_initial_deg is the plan's first row and poses.X_CO_desired its last
# (tests/test_scenario_planning.py checks both against a fresh plan).
name: plan_sim1
description: >-
  Seed 001 Simulation 1: plan from three synthetic demonstrations (6 points, 60 deg about y, two
  leave the image) on the Puma 560 eye-to-hand cell; simulate plans and tracks the plan (IBVS
  with feed-forward, seed 001 section 6.5).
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
    translation: [0.060785554, -0.06566022, 0.341914049]
    rotation: !AngleAxis {angle_deg: 179.46661971728017, axis: [-0.966507964, -0.007232598, 0.256534686]}
controller:
  # Tracking (planning.track: plan or reference) uses the depth mode and period, and the gain
  # schedule planning.tracking_gains / period instead of gain.  For the regulation run
  # (planning.track: none): at the current depth IBVS settles in the planar object's mirror-tilt
  # local minimum (6 px, 0.73 rad from the goal), at the desired depth it drives joint 4 to its
  # limit; at the mean depth it converges in about 19 s.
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
  q_initial_deg: [-5.903249, 61.945373, -190.869318, -30.330626, 10.158955, 26.978054]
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
    # drake_vs.planning.simulation_1() (the object's points are target.points).
    num_demonstrations: 3
    frame_period: 0.03333333333333333
    durations: [2.0, 2.2, 2.4]
    start_translation: [-0.06, 0.05, 0.40]
    end_translation: [0.06, -0.07, 0.34]
    start_rpy_deg: [180.0, -30.0, 0.0]
    rotation_deg: 60.0
    rotation_axis_C: [0.0, 1.0, 0.0]
    start_offsets: [[0.0, 0.0, 0.0], [0.01, 0.0, 0.005], [-0.005, 0.01, 0.0]]
    end_offsets: [[0.0, 0.004, 0.0], [0.01, -0.002, 0.0], [-0.01, -0.012, 0.005]]
    profile: constant_velocity
    pixel_noise: 0.0
    seed: 0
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
