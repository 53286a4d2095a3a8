"""emds_lab.estimation: particle filter over an object's planar pose from touch.

Pure numpy (no pybullet, no hydra): the measurement model it needs is passed
in, e.g. :class:`emds_lab.sim.clone.CloneWorld`.
"""

from emds_lab.estimation.belief import (
    effective_sample_size,
    make_belief,
    weighted_pose_stats,
    wrap_angle,
)
from emds_lab.estimation.likelihood import LikelihoodParams, log_likelihood
from emds_lab.estimation.measurement import (
    MeasurementModel,
    ObservedLinks,
    VirtualMeasurement,
    aggregate_contacts,
)
from emds_lab.estimation.particle_filter import ParticleFilter, ParticleFilterConfig
from emds_lab.estimation.resampling import resample_indices

__all__ = [
    "LikelihoodParams",
    "MeasurementModel",
    "ObservedLinks",
    "ParticleFilter",
    "ParticleFilterConfig",
    "VirtualMeasurement",
    "aggregate_contacts",
    "effective_sample_size",
    "log_likelihood",
    "make_belief",
    "resample_indices",
    "weighted_pose_stats",
    "wrap_angle",
]
