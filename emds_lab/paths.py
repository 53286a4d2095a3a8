"""Where the shipped Hydra configs live (``conf/`` next to the package)."""

from __future__ import annotations

from pathlib import Path

#: the Hydra config directory ``emds-lab`` composes from
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
