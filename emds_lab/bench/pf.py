"""Speed of the particle filter's virtual measurements and of one filter update.

``run()`` builds, for each built-in object, the main :class:`~emds_lab.sim.world.World`
(object fixed at a pose near the nominal point) and a :class:`~emds_lab.sim.clone.CloneWorld`,
and times :meth:`CloneWorld.measure` (one evaluation = one particle against the
whole hand) on one core in three situations:

* ``far``: the arm in its rest posture (hand above the objects, as at the start
  of a trial), particles drawn from the prior box - the bounding-sphere test
  skips most of them;
* ``near``: the hand touching the object, particles drawn from the prior box -
  every particle needs a query and many overlap the hand (the worst case, met
  right after the hand enters the prior box);
* ``converged``: the hand touching the object, particles within ~5 mm / 0.05 rad
  of the true pose (a converged filter at the object).

It also compares the three query modes of the clone in the ``near`` case
(300 particles), and times :meth:`ParticleFilter.update` (300 particles, every
observation fused) along a scripted approach that ends in contact and keeps
pressing for five updates. Nothing is printed.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from emds_lab.estimation.particle_filter import ParticleFilter, ParticleFilterConfig
from emds_lab.sim.clone import QUERY_MODES, CloneConfig, CloneWorld
from emds_lab.sim.robot import joint_positions
from emds_lab.sim.tactile import TactileSensor
from emds_lab.sim.world import ObjectConfig, World, WorldConfig
from emds_lab.types import Observation

OBJECTS = ("cylinder", "cross", "drill")
TRUE_POSE = (0.62, -0.02, 0.4)
NOMINAL_XY = (0.6, 0.0)


def _prior(rng: np.random.Generator, n: int) -> np.ndarray:
    half = np.array([0.1, 0.1, np.pi / 2])
    return np.array([NOMINAL_XY[0], NOMINAL_XY[1], 0.0]) + rng.uniform(-half, half, size=(n, 3))


def _set_palm(world: World, position: np.ndarray, rotation: np.ndarray) -> None:
    robot, c = world.robot, world.client_id
    quat = Rotation.from_matrix(rotation).as_quat().tolist()
    for _ in range(3):
        sol = p.calculateInverseKinematics(
            robot.body_id, robot.palm_link, position.tolist(), quat,
            maxNumIterations=200, residualThreshold=1e-6, physicsClientId=c,
        )
        for k, j in enumerate(robot.arm_joints):
            p.resetJointState(robot.body_id, j, sol[k], physicsClientId=c)


def _approach(world: World, sensor: TactileSensor, step: float = 0.002):
    """Palm moving along +x at 10 cm above the table until contact: (q, contacts) per step."""
    rotation = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    height = world.config.table_height + 0.10
    x = TRUE_POSE[0] - 0.35
    while x < TRUE_POSE[0]:
        _set_palm(world, np.array([x, TRUE_POSE[1], height]), rotation)
        p.performCollisionDetection(physicsClientId=world.client_id)
        contacts = sensor.read()
        yield joint_positions(world.client_id, world.robot), contacts
        if contacts:
            return
        x += step


def _rate(clone: CloneWorld, particles: np.ndarray, repeats: int) -> tuple[float, float]:
    """(evaluations per second, fraction of particles queried), best of ``repeats``."""
    best = np.inf
    evaluated = 0
    for _ in range(repeats):
        start = time.perf_counter()
        measurement = clone.measure(particles)
        best = min(best, time.perf_counter() - start)
        evaluated = measurement.n_evaluated
    return len(particles) / best, evaluated / len(particles)


def _bench_object(name: str, sizes: tuple[int, ...], repeats: int) -> dict:
    config = WorldConfig(objects=[ObjectConfig(name=name, pose=TRUE_POSE)])
    rng = np.random.default_rng(0)
    out: dict = {}
    with World(config) as world:
        base = (*config.robot_base, config.table_height)
        spec = world.object_specs[0]
        clones = {
            mode: CloneWorld(spec, config.table_height, base_position=base,
                             base_yaw=config.robot_base_yaw, config=CloneConfig(query=mode))
            for mode in QUERY_MODES
        }
        try:
            clone = clones["hand_body"]
            q_rest = joint_positions(world.client_id, world.robot)
            sensor = TactileSensor(world.client_id, world.robot,
                                   ignore_bodies=(world.table_id, world.plane_id))
            steps = list(_approach(world, sensor))
            q_touch, contacts = steps[-1]
            out["touch_links"] = sorted({c.link for c in contacts})
            for n in sizes:
                prior = _prior(rng, n)
                tight = np.array(TRUE_POSE) + rng.normal(size=(n, 3)) * [0.005, 0.005, 0.05]
                clone.sync(q_rest)
                far = _rate(clone, prior, repeats)
                clone.sync(q_touch)
                near = _rate(clone, prior, repeats)
                converged = _rate(clone, tight, repeats)
                for label, (rate, frac) in (("far", far), ("near", near), ("converged", converged)):
                    out[f"evals_per_s_{label}_{n}"] = round(rate)
                    out[f"queried_fraction_{label}_{n}"] = round(frac, 3)
            prior = _prior(rng, 300)
            for mode, world_clone in clones.items():
                world_clone.sync(q_touch)
                out[f"evals_per_s_near_300_{mode}"] = round(_rate(world_clone, prior, repeats)[0])
            out.update(_bench_updates(clone, steps))
        finally:
            for world_clone in clones.values():
                world_clone.close()
    return out


def _bench_updates(clone: CloneWorld, steps: list) -> dict:
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY, update_period_s=0.0),
                        clone, np.random.default_rng(1))
    pf.reset()
    times, times_contact, recoveries = [], [], 0
    sequence = steps[::3] + [steps[-1]]
    # after the first contact, keep pressing for a few updates (small joint changes)
    sequence += [(q_touch + 1e-3 * (k + 1), steps[-1][1]) for k, q_touch in
                 enumerate([steps[-1][0]] * 5)]
    for k, (q, contacts) in enumerate(sequence):
        belief = pf.update(Observation(0.1 * k, np.zeros(3), np.zeros(3), contacts, extra={"q": q}))
        if belief.updated:
            recoveries += int(belief.extra["recovered"])
            (times_contact if contacts else times).append(belief.extra["update_s"])
    all_times = times + times_contact
    return {
        "update_ms_mean_300": round(1e3 * float(np.mean(all_times)), 3),
        "update_ms_median_300": round(1e3 * float(np.median(all_times)), 3),
        "update_ms_max_300": round(1e3 * float(np.max(all_times)), 3),
        "update_ms_free_mean_300": round(1e3 * float(np.mean(times)), 3),
        "update_ms_in_contact_mean_300": round(1e3 * float(np.mean(times_contact)), 3),
        "n_updates": len(all_times),
        "n_recoveries": recoveries,
    }


def run(quick: bool = False) -> dict:
    """Particle evaluations per second (one core) and filter update cost per object.

    Parameters
    ----------
    quick : bool
        300 particles only and fewer repeats (for CI smoke runs).

    Returns
    -------
    dict
        ``{object: {figure: value}}`` plus ``"target_evals_per_s"``; figures are
        ``evals_per_s_<far|near|converged>_<n>``, ``queried_fraction_...``,
        ``evals_per_s_near_300_<query mode>``, ``update_ms_*``.
    """
    sizes = (300,) if quick else (300, 3000)
    repeats = 1 if quick else 3
    result: dict = {"target_evals_per_s": 50000}
    for name in OBJECTS:
        result[name] = _bench_object(name, sizes, repeats)
    return result
