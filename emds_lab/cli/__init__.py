"""emds_lab.cli: the command-line programs.

The console scripts start in :mod:`emds_lab.cli.entry`, which pins the floating-point code
paths (:mod:`emds_lab.numerics`) and sets one BLAS/OpenMP thread (:mod:`emds_lab.threads`)
before numpy, scipy or scikit-learn load, then runs the program's ``main``. Importing this
package or its modules sets nothing.
"""
