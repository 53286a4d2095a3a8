"""emds_lab.cli: the command-line programs. They run their numerics single-threaded
(:mod:`emds_lab.threads`), set here before numpy, scipy or scikit-learn load."""

from emds_lab.threads import single_thread_env

single_thread_env()
