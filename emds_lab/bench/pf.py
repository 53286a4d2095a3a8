"""Speed of the particle filter's virtual measurements and of one filter update, live vs field.

``run()`` builds, for each built-in object, the main :class:`~emds_lab.sim.world.World`
(object fixed at a pose near the nominal point) and a :class:`~emds_lab.sim.clone.CloneWorld`,
and times, side by side in one process, the two measurement models of
``estimator.measurement``: ``live`` (:meth:`CloneWorld.measure`, one ``getClosestPoints``
per particle) and ``field`` (:class:`~emds_lab.sim.clone_field.
FieldMeasurement`, the clone's distance field). One evaluation = one particle against the whole
hand, with the per-link reach the filter asks for at that contact pattern. Situations:

* ``far``: the arm in its rest posture (hand above the objects, as at the start
  of a trial), particles drawn from the prior box;
* ``near``: the hand touching the object, particles drawn from the prior box (the
  worst case, met right after the hand enters the prior box);
* ``converged``: the hand touching the object, particles within ~5 mm / 0.05 rad
  of the true pose (a converged filter at the object).

It also compares the three live query modes (``near``, 300 particles), times
:meth:`ParticleFilter.update` with both models along a scripted approach that ends in contact
and keeps pressing for five updates, and there checks the field against the live clone on the
filter's own particles at every update: the share of (particle, link) contact verdicts
(``distance < contact_margin``) and of found / not-found verdicts that agree, and the
correlation of the two log-likelihoods. ``update_ms_*_3000_4dof`` is the 4-DOF filter
(``estimator=particle_filter_4dof``: 3,000 particles over x, y, yaw, dz) on the same run, to
compare with the 200-ms update period. Nothing is printed.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from emds_lab.estimation.likelihood import log_likelihood, needed_range
from emds_lab.estimation.measurement import aggregate_contacts
from emds_lab.estimation.particle_filter import ParticleFilter, ParticleFilterConfig
from emds_lab.sim import surface_samples
from emds_lab.sim.clone import QUERY_MODES, CloneConfig, CloneWorld
from emds_lab.sim.clone_field import FieldMeasurement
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


def _rate(model, particles: np.ndarray, repeats: int, contacts: list) -> tuple[float, float]:
    """(evaluations per second, fraction of particles queried), best of ``repeats``."""
    saturate, reach = needed_range(aggregate_contacts(contacts, model.link_names),
                                   ParticleFilterConfig().likelihood, model.query_distance)
    best = np.inf
    evaluated = 0
    for _ in range(repeats):
        start = time.perf_counter()
        measurement = model.measure(particles, reach, saturate)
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
            surface_samples._SAMPLES.clear()  # the first trial of a process: the hand is cast
            start = time.perf_counter()
            field = FieldMeasurement(clone)
            out["field_setup_s"] = round(time.perf_counter() - start, 3)
            # a later trial's clone in the same process: same hand, samples memoised
            again = CloneWorld(spec, config.table_height, base_position=base,
                               base_yaw=config.robot_base_yaw)
            try:
                start = time.perf_counter()
                FieldMeasurement(again)
                out["field_setup_next_trial_s"] = round(time.perf_counter() - start, 4)
            finally:
                again.close()
            out["field_samples"] = len(field.samples.local)
            out["field_nodes"] = int(field.field.distance.size)
            models = {"live": clone, "field": field}
            q_rest = joint_positions(world.client_id, world.robot)
            sensor = TactileSensor(world.client_id, world.robot,
                                   ignore_bodies=(world.table_id, world.plane_id))
            steps = list(_approach(world, sensor))
            q_touch, contacts = steps[-1]
            out["touch_links"] = sorted({c.link for c in contacts})
            field.measure(_prior(rng, 10))  # compile / load the kernel outside the timings
            for n in sizes:
                prior = _prior(rng, n)
                tight = np.array(TRUE_POSE) + rng.normal(size=(n, 3)) * [0.005, 0.005, 0.05]
                for label, q, particles, sensed in (("far", q_rest, prior, []),
                                                    ("near", q_touch, prior, contacts),
                                                    ("converged", q_touch, tight, contacts)):
                    rates = {}
                    for kind, model in models.items():
                        model.sync(q)
                        rate, frac = _rate(model, particles, repeats, sensed)
                        rates[kind] = rate
                        out[f"evals_per_s_{label}_{n}_{kind}"] = round(rate)
                    out[f"queried_fraction_{label}_{n}"] = round(frac, 3)
                    out[f"speedup_{label}_{n}"] = round(rates["field"] / rates["live"], 2)
            prior = _prior(rng, 300)
            for mode, world_clone in clones.items():
                world_clone.sync(q_touch)
                out[f"evals_per_s_near_300_live_{mode}"] = round(
                    _rate(world_clone, prior, repeats, contacts)[0])
            for kind, model in models.items():
                out.update(_bench_updates(model, steps, kind))
            out.update(_bench_updates(field, steps, "field", n_particles=3000, pose_dof=4))
            out.update(_agreement(clone, field, steps))
        finally:
            for world_clone in clones.values():
                world_clone.close()
    return out


def _sequence(steps: list) -> list:
    """The scripted run: every third approach step, the contact, five presses."""
    sequence = steps[::3] + [steps[-1]]
    q_touch, contacts = steps[-1]
    return sequence + [(q_touch + 1e-3 * (k + 1), contacts) for k in range(5)]


def _bench_updates(model, steps: list, kind: str, n_particles: int = 300,
                   pose_dof: int = 3) -> dict:
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY, update_period_s=0.0,
                                             n_particles=n_particles, pose_dof=pose_dof),
                        model, np.random.default_rng(1))
    pf.reset()
    times, times_contact, recoveries = [], [], 0
    for k, (q, contacts) in enumerate(_sequence(steps)):
        belief = pf.update(Observation(0.1 * k, np.zeros(3), np.zeros(3), contacts, extra={"q": q}))
        if belief.updated:
            recoveries += int(belief.extra["recovered"])
            (times_contact if contacts else times).append(belief.extra["update_s"])
    all_times = times + times_contact
    tag = f"{n_particles}_{kind}" + ("_4dof" if pose_dof == 4 else "")
    return {
        f"update_ms_mean_{tag}": round(1e3 * float(np.mean(all_times)), 3),
        f"update_ms_max_{tag}": round(1e3 * float(np.max(all_times)), 3),
        f"update_ms_in_contact_mean_{tag}": round(1e3 * float(np.mean(times_contact)), 3),
        f"n_recoveries_{tag}": recoveries,
    }


def _agreement(clone: CloneWorld, field: FieldMeasurement, steps: list) -> dict:
    """Field vs live on the particles of a filter run (field model) at every update."""
    params = ParticleFilterConfig().likelihood
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY, update_period_s=0.0),
                        field, np.random.default_rng(2))
    pf.reset()
    contact_agree, found_agree, corr = [], [], []
    for k, (q, contacts) in enumerate(_sequence(steps)):
        particles = pf.particles_.copy()
        field.sync(q)
        observed = aggregate_contacts(contacts, clone.link_names)
        saturate, reach = needed_range(observed, params, clone.query_distance)
        live = clone.measure(particles, reach)
        fast = field.measure(particles, reach, saturate)
        contact_agree.append(np.mean((live.distance < params.contact_margin)
                                     == (fast.distance < params.contact_margin)))
        found_agree.append(np.mean(np.isfinite(live.distance) == np.isfinite(fast.distance)))
        ll_live = log_likelihood(live, observed, params, clone.query_distance)
        ll_fast = log_likelihood(fast, observed, params, clone.query_distance)
        if np.std(ll_live) > 0 and np.std(ll_fast) > 0:
            corr.append(float(np.corrcoef(ll_live, ll_fast)[0, 1]))
        pf.update(Observation(0.1 * k, np.zeros(3), np.zeros(3), contacts, extra={"q": q}))
    return {
        "agree_contact_verdict": round(float(np.mean(contact_agree)), 4),
        "agree_contact_verdict_min": round(float(np.min(contact_agree)), 4),
        "agree_found": round(float(np.mean(found_agree)), 4),
        "log_likelihood_corr_mean": round(float(np.mean(corr)), 4) if corr else None,
        "log_likelihood_corr_min": round(float(np.min(corr)), 4) if corr else None,
        "n_compared_updates": len(contact_agree),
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
        ``evals_per_s_<far|near|converged>_<n>_<live|field>``, ``speedup_...``,
        ``queried_fraction_...``, ``evals_per_s_near_300_live_<query mode>``,
        ``update_ms_*``, ``agree_*`` and ``log_likelihood_corr_*``.
    """
    sizes = (300,) if quick else (300, 3000)
    repeats = 1 if quick else 3
    result: dict = {"target_evals_per_s": 100000}
    for name in OBJECTS:
        result[name] = _bench_object(name, sizes, repeats)
    return result
