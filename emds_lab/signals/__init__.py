"""emds_lab.signals"""
