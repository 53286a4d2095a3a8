"""The commands' argument parser: a usage error is one line on stderr and exit status 2.

argparse prints the whole usage before its error line; the project's other bad inputs (a
config key, a file, a log) are one line naming what is wrong. :class:`ArgumentParser`
makes a bad argument one line too, ``prog: error: message (see prog --help)``.
"""

from __future__ import annotations

import argparse
from typing import NoReturn


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose :meth:`error` is one line, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


__all__ = ["ArgumentParser"]
