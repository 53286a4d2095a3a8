"""Silence PyBullet's C-level prints (build time at import, loader warnings).

PyBullet writes "pybullet build time: ..." to the C ``stderr`` at import and
URDF loader warnings to the C ``stdout``; Python-level redirection cannot
catch them, only duplicating the file descriptors can.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def silenced_fds(stdout: bool = True, stderr: bool = True) -> Iterator[None]:
    """Redirect file descriptors 1 and/or 2 to ``os.devnull`` inside the block."""
    targets = [fd for fd, on in ((1, stdout), (2, stderr)) if on]
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    saved = {}
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in targets:
            try:
                saved[fd] = os.dup(fd)
            except OSError:  # no such descriptor (e.g. a daemon): nothing to hide
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def import_pybullet():
    """Import pybullet without its build-time banner and return the module."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with silenced_fds():
        import pybullet
    return pybullet
