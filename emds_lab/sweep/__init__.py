"""Studies at scale: resume and failure isolation for ``emds-lab -m``, sweep progress,
and the sweep report behind ``emds-lab-report``.

The trial side (:mod:`.trial`, :mod:`.guard`) runs inside each job; the progress monitor
(:mod:`.progress`, :mod:`.callbacks`) in the sweep process; the report (:mod:`.runs`,
:mod:`.stats`, :mod:`.report`) reads finished sweep directories and needs neither.
"""

from .guard import TrialOutcome, run_trial
from .trial import TrialFailed, config_hash, is_complete

__all__ = ["TrialFailed", "TrialOutcome", "config_hash", "is_complete", "run_trial"]
