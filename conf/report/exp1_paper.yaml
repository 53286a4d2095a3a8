# The paper's Experiment 1 numbers (section IV, mean over all objects; std in the comments),
# shown beside ours by: emds-lab-report SWEEP --reference conf/report/exp1_paper.yaml
title: "Experiment 1: blind search-and-grasp, EMDS vs LMDS"
metrics: [time_to_estimate, time_to_reach, grasped, n_contacts, n_filter_updates]
contrast: condition
reference:
  label: paper (mean)
  values:
    - {match: {condition: lmds}, metric: time_to_estimate, value: 14.7}  # +- 6.2 s
    - {match: {condition: emds}, metric: time_to_estimate, value: 9.6}   # +- 5.6 s
    - {match: {condition: lmds}, metric: time_to_reach, value: 15.7}     # +- 5.0 s
    - {match: {condition: emds}, metric: time_to_reach, value: 11.0}     # +- 4.9 s
