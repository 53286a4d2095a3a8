"""Experiment 2: obstacle avoidance driven by contact signals.

``obstacles`` (the avoid-over and navigate-by-angle tasks), ``obstacles_teach`` (their
teachers), ``plots``, ``components`` (obstacle dynamics builders) and ``schemas``
(registered on import).
"""

from . import schemas  # noqa: F401  (registers the experiment's config schemas)
