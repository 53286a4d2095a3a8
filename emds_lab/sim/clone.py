"""The cloned world: virtual tactile measurements for candidate object poses.

:class:`CloneWorld` is a second, independent ``p.DIRECT`` client holding the
same robot and end effector as the main world and the object's compound
collision shape - but no object body. Before each filter update the robot's
joint positions are copied in (:meth:`CloneWorld.sync`); then, for every
particle pose ``(x, y, yaw)``, one ``getClosestPoints`` call with
``collisionShapeB`` placed at that pose returns the closest points of all
tactile links within ``query_distance`` (:meth:`CloneWorld.measure`). Nothing
is reset, stepped or moved per particle, so there are no stale contact
manifolds (see the project's facts on the reset approach).

Speed
-----
* ``query="hand_body"`` (default) queries a separate copy of the end effector
  (``assets/hand.urdf`` or ``probe.urdf``) placed at the robot's palm pose, so
  one call covers exactly the tactile links and never the arm's mesh links.
  ``"robot_body"`` queries the whole robot in one call, ``"robot_links"`` one
  call per tactile link; all three give the same answer (the benchmark
  :mod:`emds_lab.bench.pf` compares their speed).
* Particles whose object bounding sphere is farther than ``query_distance``
  from every tactile link's bounding sphere (from the link AABBs) cannot
  return a point, so they are skipped exactly (``VirtualMeasurement.evaluated``
  is False and their rows are ``inf``, as a query would give).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from emds_lab.estimation.measurement import VirtualMeasurement, link_reach
from emds_lab.sim.objects import ObjectSpec, create_collision_shape
from emds_lab.sim.quiet import silenced_fds
from emds_lab.sim.robot import END_EFFECTORS, RobotHandle, load_robot, sync_configuration

if TYPE_CHECKING:
    from emds_lab.sim.world import World

logger = logging.getLogger(__name__)

QUERY_MODES = ("hand_body", "robot_body", "robot_links")


@dataclass(frozen=True)
class CloneConfig:
    """Options of :class:`CloneWorld`.

    Attributes
    ----------
    query_distance : float
        Largest link-object distance reported (m); farther pairs give ``inf``.
    cull : bool
        Skip particles whose bounding spheres are out of reach (exact).
    query : {"hand_body", "robot_body", "robot_links"}
        Which body the queries use (same answers, different speed).
    field_spacing, sample_spacing, patch_size : float
        Grid spacing of the object's distance field, spacing of the tactile
        links' surface samples and size of their fine patches (m), for
        :class:`~emds_lab.sim.clone_field.FieldMeasurement`.
    """

    query_distance: float = 0.02
    cull: bool = True
    query: str = "hand_body"
    field_spacing: float = 0.003
    sample_spacing: float = 0.004
    patch_size: float = 0.012

    def __post_init__(self) -> None:
        if not self.query_distance >= 0.0:
            raise ValueError(f"clone.query_distance must be >= 0 m, got {self.query_distance!r}")
        for key in ("field_spacing", "sample_spacing", "patch_size"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"clone.{key} must be > 0 m, got {getattr(self, key)!r}")
        if self.query not in QUERY_MODES:
            raise ValueError(f"clone.query={self.query!r}; expected one of {list(QUERY_MODES)}")


def particle_heights(particles: np.ndarray, table_height: float) -> np.ndarray:
    """World z of each particle's object frame: the table top, plus ``dz`` for 4-DOF rows.

    Parameters
    ----------
    particles : array, shape (n, 3) or (n, 4)
    table_height : float

    Returns
    -------
    z : array, shape (n,)
    """
    z = np.full(len(particles), float(table_height))
    if particles.shape[1] == 4:
        z += particles[:, 3]
    return z


def object_bounding_sphere(spec: ObjectSpec) -> tuple[np.ndarray, float]:
    """A sphere containing the whole object, in the object frame.

    Each primitive is bounded by a sphere at its centre (sphere: its radius;
    cylinder: ``sqrt(r^2 + (h/2)^2)``; box: half its diagonal); the result is
    centred on the box around those spheres and reaches the farthest one.

    Returns
    -------
    centre : array, shape (3,)
    radius : float
    """
    centres, radii = [], []
    for prim in spec.primitives:
        if prim.kind == "sphere":
            r = prim.dimensions[0]
        elif prim.kind == "cylinder":
            r = float(np.hypot(prim.dimensions[0], 0.5 * prim.dimensions[1]))
        else:
            r = 0.5 * float(np.linalg.norm(prim.dimensions))
        centres.append(prim.position)
        radii.append(r)
    centres_a, radii_a = np.asarray(centres, dtype=float), np.asarray(radii)
    lo = (centres_a - radii_a[:, None]).min(axis=0)
    hi = (centres_a + radii_a[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = float(np.max(np.linalg.norm(centres_a - centre, axis=1) + radii_a))
    return centre, radius


class CloneWorld:
    """Virtual contact measurements from a second PyBullet client.

    Implements :class:`emds_lab.estimation.measurement.MeasurementModel`.

    Parameters
    ----------
    object_spec : ObjectSpec
        The object whose pose is estimated (its frame: see :mod:`emds_lab.sim.objects`).
    table_height : float
        World z of the table top, where the object frame sits.
    end_effector : {"hand", "probe"}
    base_position : tuple of float, shape (3,)
        Robot base position, as in the main world.
    base_yaw : float
        Robot base yaw, as in the main world.
    config : CloneConfig

    Attributes
    ----------
    client_id : int
    robot : RobotHandle
        The robot in the clone (same joint order as the main world's).
    link_names : tuple of str
        Tactile links, the column order of the measurements.
    query_distance : float
    """

    def __init__(
        self,
        object_spec: ObjectSpec,
        table_height: float,
        end_effector: str = "hand",
        base_position: tuple[float, float, float] = (0.0, 0.0, 0.0),
        base_yaw: float = 0.0,
        config: CloneConfig | None = None,
    ) -> None:
        self.config = config or CloneConfig()
        self.query_distance = float(self.config.query_distance)
        self.table_height = float(table_height)
        with silenced_fds():
            self.client_id = p.connect(p.DIRECT)
            self.robot: RobotHandle = load_robot(
                self.client_id, end_effector, tuple(base_position), base_yaw
            )
        self.object_spec = object_spec
        self.shape = create_collision_shape(self.client_id, object_spec)
        self.object_centre, self.object_radius = object_bounding_sphere(object_spec)
        self.link_names = tuple(self.robot.tactile_links)
        self._robot_links = [self.robot.tactile_links[n] for n in self.link_names]
        if self.config.query == "hand_body":
            self._load_hand_body(end_effector)
        else:
            self._query_body = self.robot.body_id
            self._query_links = self._robot_links
        self._column = {link: col for col, link in enumerate(self._query_links)}
        self._link_centres = np.zeros((len(self.link_names), 3))
        self._link_radii = np.zeros(len(self.link_names))
        self._update_link_spheres()

    @classmethod
    def from_world(
        cls, world: World, config: CloneConfig | None = None, object_index: int = 0
    ) -> CloneWorld:
        """The clone of a :class:`~emds_lab.sim.world.World`.

        Same robot, end effector, base pose and table height, and the
        collision shape of the world's object ``object_index``.
        """
        cfg = world.config
        return cls(
            world.object_specs[object_index],
            cfg.table_height,
            end_effector=cfg.end_effector,
            base_position=(cfg.robot_base[0], cfg.robot_base[1], cfg.table_height),
            base_yaw=cfg.robot_base_yaw,
            config=config,
        )

    # ------------------------------------------------------------------ sync
    def _load_hand_body(self, end_effector: str) -> None:
        urdf = resources.files("emds_lab.sim") / "assets" / END_EFFECTORS[end_effector].urdf
        cid = self.client_id
        with silenced_fds():
            body = p.loadURDF(str(urdf), useFixedBase=True, physicsClientId=cid)
        names = {p.getBodyInfo(body, physicsClientId=cid)[0].decode(): -1}
        joints = {}
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, j, physicsClientId=cid)
            names[info[12].decode()] = j
            joints[info[1].decode()] = j
        missing = [n for n in self.link_names if n not in names]
        if missing:
            raise RuntimeError(f"{urdf.name} has no links {missing} of the robot's tactile links")
        robot_joint_names = {
            j: p.getJointInfo(self.robot.body_id, j, physicsClientId=cid)[1].decode()
            for j in self.robot.movable_joints
        }
        # Which entries of q_all drive which joints of the hand copy.
        self._hand_q_index = []
        self._hand_joints = []
        for k, j in enumerate(self.robot.movable_joints):
            name = robot_joint_names[j]
            if name in joints:
                self._hand_q_index.append(k)
                self._hand_joints.append(joints[name])
        dyn = p.getDynamicsInfo(body, -1, physicsClientId=cid)
        self._hand_inertial = (dyn[3], dyn[4])
        self._query_body = body
        self._query_links = [names[n] for n in self.link_names]

    def sync(self, q_all: np.ndarray) -> None:
        """Copy the robot's configuration into the clone.

        Parameters
        ----------
        q_all : array, shape (n_dof,)
            Movable joint positions, arm then fingers (``RobotHandle.movable_joints``).
        """
        cid = self.client_id
        sync_configuration(cid, self.robot, q_all)
        if self.config.query == "hand_body":
            state = p.getLinkState(
                self.robot.body_id, self.robot.palm_link, computeForwardKinematics=True,
                physicsClientId=cid,
            )
            # resetBasePositionAndOrientation places the base's inertial frame.
            pos, orn = p.multiplyTransforms(state[4], state[5], *self._hand_inertial)
            p.resetBasePositionAndOrientation(self._query_body, pos, orn, physicsClientId=cid)
            if self._hand_joints:
                p.resetJointStatesMultiDof(
                    self._query_body,
                    self._hand_joints,
                    [[float(q_all[k])] for k in self._hand_q_index],
                    physicsClientId=cid,
                )
        self._update_link_spheres()

    def _update_link_spheres(self) -> None:
        for col, link in enumerate(self._query_links):
            lo, hi = p.getAABB(self._query_body, link, physicsClientId=self.client_id)
            lo_a, hi_a = np.asarray(lo), np.asarray(hi)
            self._link_centres[col] = 0.5 * (lo_a + hi_a)
            self._link_radii[col] = 0.5 * float(np.linalg.norm(hi_a - lo_a))

    # --------------------------------------------------------------- measure
    def reachable(self, particles: np.ndarray) -> np.ndarray:
        """Particles whose object may lie within ``query_distance`` of a tactile link.

        Parameters
        ----------
        particles : array, shape (n_particles, 3) or (n_particles, 4)
            ``(x, y, yaw)`` or ``(x, y, yaw, dz)`` (see :func:`particle_heights`).

        Returns
        -------
        mask : array of bool, shape (n_particles,)
            False only where no link can be within reach (an exact skip).
        """
        c, s = np.cos(particles[:, 2]), np.sin(particles[:, 2])
        ox, oy, oz = self.object_centre
        centres = np.column_stack(
            [particles[:, 0] + c * ox - s * oy, particles[:, 1] + s * ox + c * oy,
             particle_heights(particles, self.table_height) + oz]
        )
        gap = np.linalg.norm(centres[:, None, :] - self._link_centres[None], axis=2)
        gap -= self._link_radii[None]
        # 1e-6 m slack: AABBs and link states are single precision in Bullet.
        return gap.min(axis=1) <= self.object_radius + self.query_distance + 1e-6

    def measure(self, particles: np.ndarray, reach: np.ndarray | None = None,
                saturate: np.ndarray | None = None) -> VirtualMeasurement:
        """Predict the tactile contacts of every particle pose.

        Parameters
        ----------
        particles : array, shape (n_particles, 3) or (n_particles, 4)
            Object poses (x, y, yaw) on the table, or (x, y, yaw, dz) with
            the object frame ``dz`` above it (the 4-DOF filter).
        reach : array, shape (n_links,), optional
            Per link, the largest distance reported (m, capped at
            ``query_distance``, the default): farther is ``inf``, as if out of
            query range. The filter asks only links that sense nothing for
            less (see :func:`emds_lab.estimation.likelihood.needed_range`).
        saturate : array, shape (n_links,), optional
            Ignored: the live query is exact at every depth.

        Returns
        -------
        VirtualMeasurement
            Per particle and tactile link: the smallest signed distance, the
            link's closest point and the normal (object -> link).
        """
        particles = np.asarray(particles, dtype=float)
        if particles.ndim != 2 or particles.shape[1] not in (3, 4):
            raise ValueError(
                f"particles must have shape (n, 3) = (x, y, yaw) or (n, 4) = (x, y, yaw, dz), "
                f"got {particles.shape}"
            )
        n, n_links = len(particles), len(self.link_names)
        reach = link_reach(reach, n_links, self.query_distance)
        evaluated = self.reachable(particles) if self.config.cull else np.ones(n, dtype=bool)
        index = np.flatnonzero(evaluated)
        half = 0.5 * particles[index, 2]
        positions = np.column_stack(
            [particles[index, :2], particle_heights(particles[index], self.table_height)]
        ).tolist()
        orientations = np.column_stack(
            [np.zeros((len(index), 2)), np.sin(half), np.cos(half)]
        ).tolist()
        rows, cols, points = self._query(index, positions, orientations)

        distance = np.full((n, n_links), np.inf)
        point_on_link = np.full((n, n_links, 3), np.nan)
        normal = np.full((n, n_links, 3), np.nan)
        if rows:
            r, k = np.asarray(rows), np.asarray(cols)
            distance[r, k] = [pt[8] for pt in points]
            point_on_link[r, k] = [pt[5] for pt in points]
            normal[r, k] = [pt[7] for pt in points]
            beyond = distance > reach
            distance[beyond] = np.inf
            point_on_link[beyond] = np.nan
            normal[beyond] = np.nan
        return VirtualMeasurement(distance, point_on_link, normal, evaluated)

    def _query(self, index, positions, orientations):
        """Closest point per (particle, link): parallel lists rows, cols, raw points."""
        gcp, cid, shape, d = p.getClosestPoints, self.client_id, self.shape, self.query_distance
        body, column = self._query_body, self._column
        rows: list[int] = []
        cols: list[int] = []
        points: list[tuple] = []
        per_link = self.config.query == "robot_links"
        for i, pos, orn in zip(index.tolist(), positions, orientations):
            if per_link:
                found = []
                for link in self._query_links:
                    found.extend(
                        gcp(body, -1, d, linkIndexA=link, collisionShapeB=shape,
                            collisionShapePositionB=pos, collisionShapeOrientationB=orn,
                            physicsClientId=cid)
                    )
            else:
                found = gcp(body, -1, d, collisionShapeB=shape, collisionShapePositionB=pos,
                            collisionShapeOrientationB=orn, physicsClientId=cid)
            if not found:
                continue
            best: dict[int, tuple] = {}
            for pt in found:
                col = column.get(pt[3])
                if col is not None and (col not in best or pt[8] < best[col][8]):
                    best[col] = pt
            for col, pt in best.items():
                rows.append(i)
                cols.append(col)
                points.append(pt)
        return rows, cols, points

    # ------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Disconnect the clone's physics client (idempotent)."""
        if self.client_id is not None and p.isConnected(self.client_id):
            p.disconnect(self.client_id)
        self.client_id = None

    def __enter__(self) -> CloneWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
