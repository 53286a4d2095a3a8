"""emds_lab.cli"""
