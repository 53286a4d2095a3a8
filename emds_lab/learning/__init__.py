"""Learning from demonstrations (paper, section III-E): OD, GP-MDS reshaping, h_s.

1. Original dynamics: :class:`StableLinearDS` (constrained least squares) or
   :class:`SEDS` (stable GMM dynamics).
2. Reshaping: :class:`GPMDS`, a reshaping map learned on top of an OD, used by
   :class:`emds_lab.ds.Modulation` like a programmed map.
   :func:`converges` checks that rollouts of a learned field reach its attractor.
3. h_s: :func:`fit_activation_from_samples` (teacher's slider) or
   :func:`fit_activation_from_velocities` (eq. 6 via :func:`estimate_activation`).

All learners follow scikit-learn's conventions (hyper-parameters in ``__init__``,
``fit`` returns self, learned state ends in ``_``, ``predict(X)`` gives (n, d)
velocities), save with :func:`save_model` and load with :func:`load_model`
(JSON + npz, no pickle). Every damaged or malformed input file raises
:class:`DataError` (a ``ValueError``; :class:`DemonstrationError` and
:class:`ArtifactError` are kinds of it) naming the file and the field. This package
imports neither pybullet nor hydra.
"""

from .activation_learning import (
    ActivationEstimate,
    estimate_activation,
    fit_activation_from_samples,
    fit_activation_from_velocities,
    load_activation_samples,
    save_activation_samples,
)
from .artifacts import ArtifactError, load_artifact, save_artifact
from .convergence import ConvergenceReport, converges, guard_converges
from .demonstrations import (
    Demonstration,
    DemonstrationError,
    estimate_velocities,
    load_demonstrations,
    save_demonstrations,
    stack_demonstrations,
)
from .entry import (
    GPMDSLearnConfig,
    HsLearnConfig,
    LearnResult,
    ODLearnConfig,
    fit_gpmds_from_config,
    fit_hs_from_config,
    fit_od,
    fit_od_from_config,
    load_activation,
    load_gpmds_modulation,
    load_od,
)
from .errors import DataError
from .gp import IncrementalGP
from .gpmds import GPMDS
from .metrics import dtw_distance, relative_velocity_error, reproduce
from .plotting import plot_activation, plot_learned_field
from .registry import load_model, save_model
from .seds import SEDS
from .stable_linear import StableLinearDS
from .synthetic import CurvedDS, make_demonstrations
from .targets import reshaping_targets

__all__ = [
    "ActivationEstimate", "ArtifactError", "ConvergenceReport", "CurvedDS", "DataError",
    "Demonstration",
    "DemonstrationError",
    "GPMDS", "GPMDSLearnConfig", "HsLearnConfig", "IncrementalGP", "LearnResult",
    "ODLearnConfig", "SEDS", "StableLinearDS", "converges", "dtw_distance", "estimate_activation",
    "guard_converges",
    "estimate_velocities", "fit_activation_from_samples", "fit_activation_from_velocities",
    "fit_gpmds_from_config", "fit_hs_from_config", "fit_od", "fit_od_from_config",
    "load_activation", "load_gpmds_modulation", "load_od",
    "load_activation_samples", "load_artifact", "load_demonstrations", "load_model",
    "make_demonstrations", "plot_activation", "plot_learned_field", "relative_velocity_error",
    "reproduce", "reshaping_targets", "save_activation_samples", "save_artifact",
    "save_demonstrations",
    "save_model", "stack_demonstrations",
]
