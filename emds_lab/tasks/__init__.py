"""emds_lab.tasks"""
