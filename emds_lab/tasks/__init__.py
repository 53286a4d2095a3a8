"""The generic machinery every task shares: the closed loop (``loop``), the runner, the
task bases (``base``, ``robot``), the kinematic plant, the generic component builders and
schemas, the kinematic rollouts (the paper's Fig. 1), the learning tasks and replay.

The paper's experiments live in :mod:`emds_lab.experiments`; nothing here imports them.
"""
