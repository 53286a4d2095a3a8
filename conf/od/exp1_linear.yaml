# Experiment 1 original dynamics: linear reaching toward the attractor, which the task
# moves to the particle filter's mean at the grasp height every step. The controller caps
# the speed at 7 cm/s (plant.plant.controller.max_speed), reached beyond 3.5 cm.
defaults:
  - linear_schema
  - _self_
A: 2.0
attractor: [0.6, 0.0, 0.77]
max_speed: null
