# s = (time since the last collision onset (s), angle of the last contact force (rad)).
# Angle: horizontal plane, from the backward direction of travel to the force on the probe,
# counter-clockwise from above positive (obstacle on the left of the path -> positive),
# plus offset (the paper's mis-calibrated sensor read ~0.4 rad for a frontal collision).
defaults:
  - contact_angle_schema
  - _self_
offset: 0.4
no_contact_angle: 0.0
before_first: 100.0
on_threshold: 1.0
off_threshold: 0.4
debounce: 2
smoothing: 0.0
horizontal_only: true
