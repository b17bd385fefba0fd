# An example sweep spec (docs/studies.md): tutorial4pts over the gain and the depth mode, with a
# calibration error on the focal lengths drawn for every grid point.
#   drake-vs sweep docs/sweep_example.yaml --out results/sweep_example
description: gain x depth mode, fx/fy believed within +-20 %
scenario: tutorial4pts
overrides:
  simulation.duration: 20.0
  simulation.stop_tolerance: 1.0e-4
grid:
  controller.gain: [0.25, 0.5, 1.0, 2.0]
  controller.depth: [current, desired, mean]
random:
  samples: 3
  seed: 0
  parameters:
    sensor.calibration_error.fx_scale: {uniform: [0.8, 1.2]}
    sensor.calibration_error.fy_scale: {uniform: [0.8, 1.2]}
