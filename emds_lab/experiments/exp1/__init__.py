"""Experiment 1 (paper section IV): blind search-and-grasp by touch.

``search_grasp`` (the task), ``teach_hs`` (the scripted teacher of h_s), ``plots``
(Fig. 7), ``components`` (the approach-from-above modulation) and ``schemas`` (registered
on import).
"""

from . import schemas  # noqa: F401  (registers the experiment's config schemas)
