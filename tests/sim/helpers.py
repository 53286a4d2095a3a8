"""Small builders shared by the sim tests."""

import numpy as np

from emds_lab.sim.objects import ObjectSpec
from emds_lab.sim.plant import PlantConfig, PyBulletPlant
from emds_lab.sim.world import ObjectConfig, World, WorldConfig

TABLE = 0.6
#: A fixed 10 x 10 x 30 cm box, as a YAML-style definition.
BOX = {"primitives": [{"kind": "box", "size": [0.1, 0.1, 0.3], "position": [0, 0, 0.15]}]}


def box_object(x: float, y: float) -> ObjectConfig:
    ObjectSpec.from_dict({"name": "box", **BOX})  # validates
    return ObjectConfig(name="box", spec=BOX, pose=(x, y, 0.0))


def make_plant(end_effector="hand", objects=(), config=None, **world) -> PyBulletPlant:
    cfg = WorldConfig(end_effector=end_effector, objects=list(objects), table_height=TABLE, **world)
    return PyBulletPlant(World(cfg), config or PlantConfig())


def run(plant, velocity, seconds, attractor=None):
    """Command a constant velocity; return observations at every control step."""
    if attractor is not None:
        plant.set_attractor(attractor)
    out = []
    for _ in range(int(round(seconds / plant.dt))):
        plant.command(np.asarray(velocity, dtype=float))
        plant.step()
        out.append(plant.observe())
    return out
