"""Benchmarks: each module has ``run(quick=False) -> dict`` of JSON figures.

The ``emds-lab-bench`` CLI prints them; the modules print nothing.
"""
