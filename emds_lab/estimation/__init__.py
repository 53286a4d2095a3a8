"""emds_lab.estimation: particle filter over an object's planar pose from touch.

Pure numpy (no pybullet, no hydra): the measurement model it needs is passed
in, e.g. :class:`emds_lab.sim.clone.CloneWorld`.

The names below are imported on first use (PEP 562), so that the config schemas can
read :class:`~emds_lab.estimation.config.ParticleFilterConfig` (the one source of the
filter's parameters) without importing the filter and its dependencies.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOME = {
    "effective_sample_size": "belief",
    "make_belief": "belief",
    "weighted_pose_stats": "belief",
    "wrap_angle": "belief",
    "LikelihoodParams": "likelihood",
    "log_likelihood": "likelihood",
    "MeasurementModel": "measurement",
    "ObservedLinks": "measurement",
    "VirtualMeasurement": "measurement",
    "aggregate_contacts": "measurement",
    "ParticleFilter": "particle_filter",
    "ParticleFilterConfig": "config",
    "resample_indices": "resampling",
}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
