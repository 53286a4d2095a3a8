"""A run that is killed mid-way: writes for a while, then SIGKILLs itself (no close()).

Usage: python kill_writer.py OUT.mcap WRITE_S STALL_S FLUSH_INTERVAL_S

Chunks are large (64 MiB), so only the flush timer closes them.

Writes LoopState messages with t = wall seconds since start for WRITE_S
seconds, prints the last written t and the message count as JSON on stdout,
waits STALL_S seconds (a run busy elsewhere), then kills itself with SIGKILL.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time

import numpy as np

from emds_lab.log import RunLogger


def main() -> None:
    out, write_s, stall_s, interval = sys.argv[1], *map(float, sys.argv[2:5])
    log = RunLogger(out, flush_interval_s=interval, chunk_size=64 * 2**20)
    log.add_metadata("config", {"seed": "1"})
    start = time.monotonic()
    i, t = 0, 0.0
    while t < write_s:
        t = time.monotonic() - start
        log.write("/loop_state", "emds_lab.LoopState",
                  {"t": t, "x": np.array([t, 0.0]), "xdot_des": np.zeros(2), "s": [0.0],
                   "h": 0.0, "attractor": [0.0, 0.0], "extra": {"i": i}}, t)
        i += 1
        time.sleep(2e-4)
    sys.stdout.write(json.dumps({"last_t": t, "n_written": i}) + "\n")
    sys.stdout.flush()
    time.sleep(stall_s)
    os.kill(os.getpid(), signal.SIGKILL)


if __name__ == "__main__":
    main()
