# The PyBullet robot: a torque-controlled KUKA iiwa with the project's tactile hand (or the
# force-torque probe), a passive DS controller, compliant fingers. Keys are checked by
# emds_lab.sim.world.WorldConfig and emds_lab.sim.plant.PlantConfig.
defaults:
  - pybullet_schema
  - _self_
world:
  gui: false               # true opens the PyBullet GUI (never needed)
  dt: 0.001                # physics step: 1 kHz torque control
  end_effector: hand       # hand | probe
  table_height: 0.6
  objects:
    - ${object}
plant:
  control_period: 0.01     # the EMDS loop runs at 100 Hz, the torque loop at 1 kHz
  model_update_every: 10
  settle_time: 0.3
  read_wrench: true
  controller:
    damping_along: 130.0   # N s/m, along the desired velocity (paper: 130)
    damping_across: 100.0
    max_speed: 0.07        # m/s (paper: 7 cm/s)
