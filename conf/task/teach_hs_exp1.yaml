# @package _global_
# Teaching h_s for Experiment 1: the search-and-grasp task driven by a teacher's slider h
# (scripted teacher headless; a PyBullet GUI slider with plant.world.gui=true). Writes
# teacher_samples.npz (s, h), fig4_hs.png (GP h_s with samples and +-2 std) and Fig. 7.
# Merge several runs into emds_lab/data/exp1_teacher_samples.npz with
#   python -m emds_lab.experiments.exp1.teach_hs OUT.npz RUN_DIR...
defaults:
  - /task/teach_hs_exp1_schema@task
  - override /od: exp1_linear
  - override /modulation: exp1_approach
  - override /hs_model: exp1_gp  # replaced by the teacher's slider at run time
  - override /signal: pf_covariance
  - override /plant: pybullet
  - override /estimator: particle_filter
  - override /object: cylinder
  - _self_

task:
  name: teach_hs_exp1
  duration: 20.0
  x0: [0.45, -0.25, 0.77]
  # task.teacher.*: emds_lab.experiments.exp1.schemas.TeacherConfig (defaults there)
plant:
  world:
    dt: 0.002
