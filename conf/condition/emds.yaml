# @package _global_
# EMDS: the task's own learned h_s(s) (the hs_model its task file selects). Nothing to
# override; naming the condition puts it into the run's overrides for the report.
