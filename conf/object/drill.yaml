# The drill of the paper's Fig. 5(b), fixed to the table; its pose (x, y, yaw) is drawn from
# the seed uniformly in +-pose_box around nominal_xy unless pose is set. grasp_yaw (object
# frame, rad; null: any) is the line the fingers close along, repeating every grasp_period
# (emds_lab.experiments.exp1.wrist).
name: drill
spec: null
pose: null
nominal_xy: [0.6, 0.0]
pose_box: [0.1, 0.1, 1.5707963267948966]
fixed: true
# the fingers close across the horizontal body (object y), a line: period pi
grasp_yaw: 1.5707963267948966
grasp_period: 3.141592653589793
