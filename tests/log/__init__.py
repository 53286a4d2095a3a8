"""Tests of emds_lab.log and the replay CLI."""
