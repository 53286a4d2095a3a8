"""Fixtures of the estimation tests: real main worlds and cloned worlds."""

import pytest

from emds_lab.sim.clone import CloneConfig, CloneWorld

from .touch_world import TouchWorld


@pytest.fixture
def make_worlds():
    """Factory: (main TouchWorld with the object at a true pose, its CloneWorld)."""
    opened = []

    def make(object_name, true_pose, clone_config=None):
        main = TouchWorld(object_name, true_pose)
        clone = CloneWorld.from_world(main.world, clone_config or CloneConfig())
        opened.extend([main, clone])
        return main, clone

    yield make
    for world in opened:
        world.close()
