"""``python -m emds_lab.cli ARGS``: the same as ``emds-lab ARGS`` (pinned numerics)."""

from emds_lab.cli.entry import app

app()
