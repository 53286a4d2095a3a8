"""Speed of the PyBullet plant: physics steps per second with the controller on.

For each end effector, a plant (1 kHz physics, 10 ms control period by
default) runs a scripted closed loop for ``sim_seconds`` of simulated time:
the grasp point follows a slow circle that passes over the object (a fixed
cylinder), the finger coupling closes the hand near the circle's centre, and
``observe()`` is called every control step (contacts, wrist wrench, extras),
as a trial does. No estimator and no logging: those have their own
benchmarks. Each figure is the best of ``repeats`` runs, because the machine
is shared; ``stepSimulation`` time is measured separately to show how much of
a physics step is PyBullet itself.
"""

from __future__ import annotations

import math
import time

import numpy as np

from emds_lab.sim.plant import PlantConfig, PyBulletPlant
from emds_lab.sim.quiet import import_pybullet
from emds_lab.sim.world import ObjectConfig, World, WorldConfig

p = import_pybullet()  # without its build-time banner on stderr

CENTRE = np.array([0.6, 0.0, 0.82])
RADIUS = 0.08


def _circle_velocity(t: float, x: np.ndarray) -> np.ndarray:
    """A 7 cm/s-bounded DS around CENTRE: tangential circle plus radial pull."""
    omega = 0.5
    target = CENTRE + RADIUS * np.array([math.cos(omega * t), math.sin(omega * t), 0.0])
    return np.clip(2.0 * (target - x), -0.05, 0.05)


def _one_run(end_effector: str, sim_seconds: float, dt: float = 0.001) -> dict:
    world = World(
        WorldConfig(
            end_effector=end_effector, dt=dt, objects=[ObjectConfig(pose=(0.6, 0.0, 0.0))]
        )
    )
    plant = PyBulletPlant(world, PlantConfig(model_update_every=max(1, round(0.01 / dt))))
    try:
        obs = plant.reset(CENTRE + [RADIUS, 0.0, 0.0])
        plant.set_attractor(CENTRE)
        step_time = 0.0
        original = world.step

        def timed_step() -> None:
            nonlocal step_time
            start = time.perf_counter()
            p.stepSimulation(physicsClientId=world.client_id)
            step_time += time.perf_counter() - start
            world.t += world.config.dt

        world.step = timed_step
        n_control = int(round(sim_seconds / plant.dt))
        contacts = 0
        cpu_start = time.process_time()
        start = time.perf_counter()
        for _ in range(n_control):
            plant.command(_circle_velocity(obs.t, obs.x))
            plant.step()
            obs = plant.observe()
            contacts += bool(obs.contacts)
        wall = time.perf_counter() - start
        cpu = time.process_time() - cpu_start
        world.step = original
        n_physics = n_control * plant.substeps
        return {
            "wall_s": wall,
            "us_per_physics_step": 1e6 * wall / n_physics,
            "cpu_us_per_physics_step": 1e6 * cpu / n_physics,
            "us_stepSimulation": 1e6 * step_time / n_physics,
            "contact_fraction": contacts / n_control,
            "n_physics": n_physics,
        }
    finally:
        plant.close()


def run(quick: bool = False) -> dict:
    """Measure the plant's speed.

    Parameters
    ----------
    quick : bool
        3 s of simulated time and one repeat instead of 30 s and three.

    Returns
    -------
    figures : dict
        Per case (``hand`` and ``probe`` at 1 kHz, ``hand_dt_2ms`` at 500 Hz
        physics with the same 10 ms control period): ``physics_steps_per_s``,
        ``us_per_physics_step`` (whole plant: controller, fingers, sensors,
        observe; wall clock), ``cpu_us_per_physics_step`` (the same in
        process CPU time, less sensitive to a busy machine),
        ``us_stepSimulation`` (PyBullet's share),
        ``real_time_factor`` and ``wall_s_per_30s_trial`` (plant only), and
        the fraction of control steps with a contact.
    """
    sim_seconds, repeats = (3.0, 1) if quick else (30.0, 3)
    out: dict = {"sim_seconds": sim_seconds, "repeats": repeats}
    cases = {"hand": ("hand", 0.001), "probe": ("probe", 0.001), "hand_dt_2ms": ("hand", 0.002)}
    for key, (end_effector, dt) in cases.items():
        best = min((_one_run(end_effector, sim_seconds, dt) for _ in range(repeats)),
                   key=lambda r: r["wall_s"])
        out[key] = {
            "physics_dt": dt,
            "physics_steps_per_s": round(best["n_physics"] / best["wall_s"]),
            "us_per_physics_step": round(best["us_per_physics_step"], 1),
            "cpu_us_per_physics_step": round(best["cpu_us_per_physics_step"], 1),
            "us_stepSimulation": round(best["us_stepSimulation"], 1),
            "real_time_factor": round(sim_seconds / best["wall_s"], 1),
            "wall_s_per_30s_trial": round(30.0 * best["wall_s"] / sim_seconds, 2),
            "contact_fraction": round(best["contact_fraction"], 2),
        }
    return out
