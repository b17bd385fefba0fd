# The classical figure pair (Chaumette 1998; Chaumette & Hutchinson 2006, figs. 2 and 8): PBVS
# moves the camera on a straight line and turns it at a constant rate, blind to the image, so
# the target's points leave the image on the way; IBVS, servoing the points themselves, keeps
# them in view.  Run `drake-vs compare pbvs_out_of_view` to see the laws side by side.
name: pbvs_out_of_view
description: >-
  Four coplanar points; initial cMo = translation (0, 0, 1.2) m, roll-pitch-yaw (0, -60, 150)
  deg; desired cMo = translation (0, 0, 0.75) m; lambda 0.5, 25 Hz, PBVS on the estimated pose.
  Expected verdict: features lost (a point leaves the image at 0.6 s); with law ibvs the
  points stay in view and the run converges.
camera:
  width: 640
  height: 480
  fx: 800.0
  fy: 800.0
target:
  points: [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]
poses:
  X_CO_initial:
    translation: [0.0, 0.0, 1.2]
    rotation: !Rpy {deg: [0.0, -60.0, 150.0]}
  X_CO_desired:
    translation: [0.0, 0.0, 0.75]
controller:
  law: pbvs
  gain: 0.5
  depth: current
  period: 0.04
simulation:
  duration: 40.0
  stop_tolerance: 1.0e-6
