"""emds_lab: Externally Modulated Dynamical Systems (EMDS) experiments.

The model lives in :mod:`emds_lab.ds` (pure numpy), learning in
:mod:`emds_lab.learning`; both import neither pybullet nor hydra.

Importing the package changes nothing in the process (environment, random state, logging,
matplotlib). The command-line programs pin the floating-point code paths that differ between
x86-64 CPUs before numpy loads; a script that wants the same trials bit for bit calls
:func:`emds_lab.numerics.pin` first (:mod:`emds_lab.numerics`).
"""

__version__ = "0.1.0"
