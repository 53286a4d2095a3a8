# s = time since the last collision onset (s), from the wrist force only (threshold +
# hysteresis + debounce); before_first before the first collision. emds_lab.signals.contact.
defaults:
  - contact_timer_schema
  - _self_
before_first: 100.0
on_threshold: 1.0     # N (free motion reads < 0.1 N; the controller pushes up to ~9 N)
off_threshold: 0.4    # N (hysteresis)
debounce: 2           # samples (20 ms at the 100 Hz loop)
smoothing: 0.0
horizontal_only: false
