"""emds_lab.sim: the PyBullet robot world (iiwa, tactile hand or probe, objects).

Modules, one concept each:

* :mod:`~emds_lab.sim.objects` - objects as data (cylinder, cross, drill, YAML-defined)
  and their compound collision shapes;
* :mod:`~emds_lab.sim.robot` - the iiwa with the project's hand or probe as one URDF;
* :mod:`~emds_lab.sim.world` - plane, table, robot, objects in one physics client;
* :mod:`~emds_lab.sim.tactile` - tactile contacts and the wrist force-torque sensor;
* :mod:`~emds_lab.sim.controller` - the passive DS controller of the arm;
* :mod:`~emds_lab.sim.fingers` - the finger DS coupled to the arm, compliant at contact;
* :mod:`~emds_lab.sim.plant` - all of it as an :class:`emds_lab.types.Plant`;
* :mod:`~emds_lab.sim.clone` - the cloned world of the particle filter.

Importing this package imports pybullet quietly (its build-time banner is
hidden), so every submodule can ``import pybullet`` as usual.
"""

from emds_lab.sim.quiet import import_pybullet, silenced_fds

import_pybullet()

__all__ = ["silenced_fds"]
