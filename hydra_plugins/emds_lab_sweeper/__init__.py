"""The emds_lab sweeper, a Hydra plugin (``hydra/sweeper=emds``, the project's default)."""
