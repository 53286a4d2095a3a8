"""emds_lab's Hydra plugins: the sweeper (``hydra/sweeper=emds``) and the local launcher
(``hydra/launcher=local``), the project's defaults for ``emds-lab -m``."""
