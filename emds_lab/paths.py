"""Where the shipped Hydra configs live.

The checkout keeps them in ``conf/`` at its top; a wheel installs the same folder as
``emds_lab/conf`` (``pyproject.toml``, ``setup.py``). :data:`CONF_DIR` is the installed one
where it exists, else the checkout's (an editable install). Standard library only.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
#: where the configs can be, in that order: a regular install, then a source checkout
CONF_CANDIDATES = (_PACKAGE / "conf", _PACKAGE.parent / "conf")
#: the Hydra config directory ``emds-lab`` composes from (the first candidate holding
#: ``config.yaml``; the first candidate when none does, see :func:`missing_conf`)
CONF_DIR = next((d for d in CONF_CANDIDATES if (d / "config.yaml").is_file()), CONF_CANDIDATES[0])


def missing_conf(prog: str) -> str | None:
    """One line saying that the configs are missing (a broken installation), or ``None``."""
    if (CONF_DIR / "config.yaml").is_file():
        return None
    where = " or ".join(str(d) for d in CONF_CANDIDATES)
    return (f"{prog}: config directory not found: no config.yaml in {where}; the installation "
            "is incomplete (reinstall emds-lab)")
