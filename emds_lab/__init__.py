"""emds_lab: Externally Modulated Dynamical Systems (EMDS) experiments.

The model lives in :mod:`emds_lab.ds` (pure numpy), learning in
:mod:`emds_lab.learning`; both import neither pybullet nor hydra.
"""

__version__ = "0.1.0"
