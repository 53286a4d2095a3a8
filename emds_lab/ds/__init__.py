"""The EMDS model in pure numpy: ``xdot = M(x, s) f(x)``.

Imports neither pybullet nor hydra, so it can run in a notebook or on a real robot.
"""

from .activation import (
    Activation,
    ConstantActivation,
    GPActivation,
    LogisticActivation,
    SmoothStepActivation,
    TableActivation,
)
from .emds import EMDS
from .integrate import integrate_step, rollout
from .locality import BumpLocality, GaussianLocality, smoothstep
from .maps import IdentityMap, ProgrammedMap, ReshapingMap
from .modulation import Modulation
from .original import LinearDS, OriginalDynamics, cap_speed
from .rotations import rodrigues, rotation_matrix_2d

__all__ = [
    "Activation", "BumpLocality", "ConstantActivation", "EMDS", "GPActivation",
    "GaussianLocality", "IdentityMap", "LinearDS", "LogisticActivation", "Modulation",
    "OriginalDynamics", "ProgrammedMap", "ReshapingMap", "SmoothStepActivation",
    "TableActivation", "cap_speed", "integrate_step", "rodrigues", "rollout",
    "rotation_matrix_2d", "smoothstep",
]
