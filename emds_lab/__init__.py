"""emds_lab: Externally Modulated Dynamical Systems (EMDS) experiments.

The model lives in :mod:`emds_lab.ds` (pure numpy), learning in
:mod:`emds_lab.learning`; both import neither pybullet nor hydra.

Importing the package first pins the floating-point code paths that differ between x86-64
CPUs (:mod:`emds_lab.numerics`), so that a seed gives the same trial bit for bit on any of
them; it must therefore come before numpy's import to act in this process.
"""

from emds_lab.numerics import pin as _pin

_pin()

__version__ = "0.1.0"
