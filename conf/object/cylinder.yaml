# The cylinder of the paper's Fig. 5(b), fixed to the table; its pose (x, y, yaw) is drawn from
# the seed uniformly in +-pose_box around nominal_xy unless pose is set.
name: cylinder
spec: null
pose: null
nominal_xy: [0.6, 0.0]
pose_box: [0.1, 0.1, 1.5707963267948966]
fixed: true
