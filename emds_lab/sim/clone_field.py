"""Vectorised virtual measurements from distance data computed by the cloned world.

:class:`FieldMeasurement` answers the same question as
:meth:`emds_lab.sim.clone.CloneWorld.measure` - per particle pose and tactile
link: signed distance, the link's closest point and the normal - with compiled
array code instead of one ``getClosestPoints`` call per particle. Everything it knows
comes from the clone's PyBullet client:

* the object's **distance field** (:func:`object_field`): a regular grid in
  the object frame over the object's bounding box plus a pad; at each node a
  point sphere is queried against the object's collision shape with
  ``getClosestPoints`` (signed distance and the normal object -> node). Built
  once per object shape and grid, kept in memory and in an ``.npz`` cache
  (``$EMDS_LAB_CACHE`` or ``~/.cache/emds_lab``, read with
  ``allow_pickle=False``);
* the tactile links' **surface samples** (:func:`link_samples`): the hits of
  a ``rayTestBatch`` grid cast at each link of the clone's query body along
  the link's six axis directions, stored in the link's frame and grouped into
  fine patches of about ``patch_size`` and coarse patches of three times that.

A measurement moves the samples with the synced links (:meth:`FieldMeasurement.sync`)
and, per particle pose and link, searches the link's closest sample in the
particle's object frame (:func:`emds_lab.sim._field_kernel.closest_samples`,
compiled with numba): patches are skipped by a bound that cannot drop the
closest sample, samples are scored by trilinear interpolation of the field.
The closest sample's position is the link's closest point, the interpolated
field normal there (rotated into the world) the normal.

It is an approximation of the live query (grid spacing 3 mm, samples 4 mm by
default); ``emds_lab.bench.pf`` reports how often the two agree on each link's
contact / no-contact verdict and how well the filter's log-likelihoods
correlate, and ``estimator.measurement=live`` keeps the live path.
"""

from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from scipy.ndimage import map_coordinates

from emds_lab.budgets import read_npz
from emds_lab.estimation.measurement import VirtualMeasurement, link_reach
from emds_lab.sim.clone import particle_heights
from emds_lab.sim.objects import ObjectSpec

logger = logging.getLogger(__name__)

_MAX_RAYS = 16000  # below pybullet's MAX_RAY_INTERSECTION_BATCH_SIZE (16384)
_FIELD_VERSION = 2
_FIELD_ARRAYS = ("origin", "spacing", "distance", "normal", "pad")  # a cache file's arrays


@dataclass(frozen=True)
class ObjectField:
    """Signed distance and normal of an object on a grid in its frame.

    Attributes
    ----------
    origin : array, shape (3,)
        Object-frame position of node (0, 0, 0) (m).
    spacing : float
        Grid spacing (m).
    distance : array, shape (nx, ny, nz)
        Signed distance node -> object (m, negative inside), clipped to ``pad``.
    normal : array, shape (3, nx, ny, nz)
        Unit normal object -> node (zero where nothing lies within ``pad``).
    pad : float
        Distances are exact up to this (m); the grid extends this far beyond
        the object's bounding box.
    """

    origin: np.ndarray
    spacing: float
    distance: np.ndarray
    normal: np.ndarray
    pad: float

    def grid_coordinates(self, points: np.ndarray) -> np.ndarray:
        """Fractional node indices of object-frame points, shape (3, n), from (n, 3)."""
        return ((points - self.origin) / self.spacing).T

    def normal_at(self, points: np.ndarray) -> np.ndarray:
        """Trilinear normal at object-frame points (n, 3), renormalised; shape (n, 3)."""
        coords = self.grid_coordinates(points)
        normal = np.stack([map_coordinates(self.normal[k], coords, order=1, mode="nearest",
                                           prefilter=False) for k in range(3)], axis=1)
        return normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)


def _object_box(spec: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """The object's axis-aligned bounding box in its frame: lo, hi, shape (3,) each."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for prim in spec.primitives:
        rot = np.asarray(p.getMatrixFromQuaternion(prim.orientation)).reshape(3, 3)
        if prim.kind == "sphere":
            extent = np.full(3, prim.dimensions[0])
        elif prim.kind == "cylinder":
            radius, height = prim.dimensions
            axis = np.abs(rot[:, 2])
            extent = axis * 0.5 * height + np.sqrt(np.maximum(0.0, 1.0 - axis**2)) * radius
        else:
            extent = np.abs(rot) @ (0.5 * np.asarray(prim.dimensions))
        lo = np.minimum(lo, np.asarray(prim.position) - extent)
        hi = np.maximum(hi, np.asarray(prim.position) + extent)
    return lo, hi


def _cache_path(spec: ObjectSpec, spacing: float, pad: float) -> Path:
    key = repr((_FIELD_VERSION, spec.primitives, round(spacing, 9), round(pad, 9),
                p.getAPIVersion())).encode()
    root = Path(os.environ.get("EMDS_LAB_CACHE", Path.home() / ".cache" / "emds_lab"))
    return root / "fields" / f"{spec.name}-{hashlib.sha256(key).hexdigest()[:16]}.npz"


_MEMORY: dict[Path, ObjectField] = {}


def object_field(client_id: int, shape: int, spec: ObjectSpec, spacing: float,
                 pad: float) -> ObjectField:
    """The object's distance field, from memory, the disk cache, or the clone.

    Parameters
    ----------
    client_id : int
        The clone's physics client.
    shape : int
        The object's collision shape in that client (object frame = shape frame).
    spec : ObjectSpec
        The same object (its primitives key the cache and bound the grid).
    spacing, pad : float
        Grid spacing and pad beyond the bounding box (m).
    """
    path = _cache_path(spec, spacing, pad)
    if path in _MEMORY:
        return _MEMORY[path]
    field = None
    if path.exists():
        try:
            data = read_npz(path, members=_FIELD_ARRAYS)
            field = ObjectField(data["origin"], float(data["spacing"]), data["distance"],
                                data["normal"], float(data["pad"]))
        except (OSError, KeyError, ValueError) as err:
            logger.warning("ignoring unreadable distance-field cache %s: %s", path, err)
    if field is None:
        field = _build_field(client_id, shape, spec, spacing, pad)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")  # workers may race
            np.savez(tmp, origin=field.origin, spacing=field.spacing, distance=field.distance,
                     normal=field.normal, pad=field.pad)
            tmp.replace(path)
        except OSError as err:
            logger.warning("could not cache the distance field at %s: %s", path, err)
    _MEMORY[path] = field
    return field


def _build_field(client_id: int, shape: int, spec: ObjectSpec, spacing: float,
                 pad: float) -> ObjectField:
    lo, hi = _object_box(spec)
    origin = lo - pad
    counts = np.ceil((hi + pad - origin) / spacing).astype(int) + 1
    axes = [origin[k] + spacing * np.arange(counts[k]) for k in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    point_radius = 1e-4
    point = p.createCollisionShape(p.GEOM_SPHERE, radius=point_radius, physicsClientId=client_id)
    distance = np.full(len(nodes), pad)
    normal = np.zeros((len(nodes), 3))
    gcp = p.getClosestPoints
    try:
        for i, node in enumerate(nodes.tolist()):
            found = gcp(-1, -1, pad, collisionShapeA=point, collisionShapeB=shape,
                        collisionShapePositionA=node, collisionShapePositionB=(0.0, 0.0, 0.0),
                        physicsClientId=client_id)
            if found:
                best = min(found, key=lambda pt: pt[8])
                distance[i] = min(best[8] + point_radius, pad)
                # between two bare shapes pybullet reports the normal from A (the
                # node) to B (the object), the other way than for CloneWorld.measure's
                # body-shape query: negated, it points object -> node like those
                normal[i] = -np.asarray(best[7])
    finally:
        p.removeCollisionShape(point, physicsClientId=client_id)
    logger.info("built the %s distance field: %d nodes at %.1f mm", spec.name, len(nodes),
                1e3 * spacing)
    return ObjectField(origin, float(spacing), distance.reshape(counts),
                       np.moveaxis(normal.reshape(*counts, 3), -1, 0).copy(), float(pad))


@dataclass(frozen=True)
class Patches:
    """Groups of consecutive items (samples, or finer patches), sorted by link.

    Attributes
    ----------
    start : array of int, shape (n + 1,)
        Patch j holds items ``start[j]:start[j + 1]``.
    link : array of int, shape (n,)
        Column (tactile-link index) of each patch.
    local_centre : array, shape (n, 3)
        Centre of the patch's samples in the link frame.
    radius : array, shape (n,)
        Largest distance of a sample of the patch from its centre (m).
    """

    start: np.ndarray
    link: np.ndarray
    local_centre: np.ndarray
    radius: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.start)


@dataclass(frozen=True)
class LinkSamples:
    """Surface samples of the tactile links in a three-level hierarchy.

    Links contain coarse patches, coarse patches fine patches, fine patches
    samples; everything is sorted by link so that the pairs (particle, link)
    stay contiguous when a measurement expands one level into the next.

    Attributes
    ----------
    local : array, shape (n_samples, 3)
        Sample positions in their link's frame (the frame pybullet reports
        with ``getLinkState(...)[0:2]`` / ``getBasePositionAndOrientation``).
    link_of_sample : array of int, shape (n_samples,)
    fine : Patches
        Groups of samples (about ``patch_size``).
    coarse : Patches
        Groups of fine patches (about ``3 * patch_size``).
    """

    local: np.ndarray
    link_of_sample: np.ndarray
    fine: Patches
    coarse: Patches


def _group(points: np.ndarray, size: float) -> list[np.ndarray]:
    """Indices of ``points`` (m, 3) per cubic cell of ``size``, cells in lexicographic order."""
    _, cell = np.unique(np.floor(points / size).astype(np.int64), axis=0, return_inverse=True)
    cell = cell.ravel()
    order = np.argsort(cell, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(cell[order])) + 1)


def _patches(groups: list[np.ndarray], points: np.ndarray, links: list[int]) -> Patches:
    centres = np.stack([points[g].mean(axis=0) for g in groups])
    radius = np.array([np.linalg.norm(points[g] - c, axis=1).max() for g, c in
                       zip(groups, centres)])
    start = np.concatenate([[0], np.cumsum([len(g) for g in groups])])
    return Patches(start, np.asarray(links), centres, radius)


def link_frame(client_id: int, body: int, link: int) -> tuple[np.ndarray, np.ndarray]:
    """World position (3,) and rotation matrix (3, 3) of a link's (inertial) frame."""
    if link == -1:
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
    else:
        pos, orn = p.getLinkState(body, link, computeForwardKinematics=True,
                                  physicsClientId=client_id)[:2]
    return np.asarray(pos), np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)


_SAMPLES: dict[tuple, LinkSamples] = {}


def _samples_key(client_id: int, body: int, links: list[int], spacing: float,
                 patch_size: float) -> tuple:
    """What the ray-cast samples depend on: the body's name and pose, every link's collision
    shapes (type, sizes, mesh file, local frame; a mesh loaded from a URDF may report no
    file name, so the links' AABBs too), the joint positions (other links may occlude a
    link) and the spacings. Equal keys give equal samples."""
    cid = client_id
    all_links = range(-1, p.getNumJoints(body, physicsClientId=cid))
    shapes = tuple(tuple(_rounded(item[2:]) for item in
                         p.getCollisionShapeData(body, link, physicsClientId=cid))
                   for link in all_links)
    boxes = tuple(_rounded(p.getAABB(body, link, physicsClientId=cid)) for link in all_links)
    joints = tuple(round(p.getJointState(body, j, physicsClientId=cid)[0], 9)
                   for j in range(p.getNumJoints(body, physicsClientId=cid)))
    return (p.getBodyInfo(body, physicsClientId=cid),
            _rounded(p.getBasePositionAndOrientation(body, physicsClientId=cid)), shapes, boxes,
            joints, tuple(links), round(spacing, 9), round(patch_size, 9))


def _rounded(value):
    if isinstance(value, float):
        return round(value, 9)
    if isinstance(value, (tuple, list)):
        return tuple(_rounded(v) for v in value)
    return value


def link_samples(client_id: int, body: int, links: list[int], spacing: float,
                 patch_size: float) -> LinkSamples:
    """Sample the surfaces of ``links`` of ``body`` by ray casting in the clone (memoised).

    For each link, a cube around its AABB is swept by parallel rays along the
    link frame's +-x, +-y, +-z (one ray per ``spacing`` on the cube's face);
    the hits on that link (not on other links in front of it) are the samples,
    deduplicated to one per ``spacing / 2`` cell. The result is kept in memory
    for this process, keyed by the links' collision geometry and the joint
    positions (:func:`_samples_key`): each trial's clone asks for the same hand.
    """
    key = _samples_key(client_id, body, links, spacing, patch_size)
    if key not in _SAMPLES:
        _SAMPLES[key] = _cast_link_samples(client_id, body, links, spacing, patch_size)
    return _SAMPLES[key]


def _cast_link_samples(client_id: int, body: int, links: list[int], spacing: float,
                       patch_size: float) -> LinkSamples:
    # Alone in empty space: other bodies of the clone (the robot's own hand under the
    # hand copy after a sync) would stop the rays first. Samples are stored in link frames.
    pose = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
    p.resetBasePositionAndOrientation(body, (0.0, 0.0, 1000.0), pose[1],
                                      physicsClientId=client_id)
    try:
        p.performCollisionDetection(physicsClientId=client_id)  # fresh AABBs for the rays
        per_link = _cast_samples(client_id, body, links, spacing)
    finally:
        p.resetBasePositionAndOrientation(body, *pose, physicsClientId=client_id)
        p.performCollisionDetection(physicsClientId=client_id)
    return _hierarchy(per_link, patch_size)


def _cast_samples(client_id: int, body: int, links: list[int], spacing: float
                  ) -> list[np.ndarray]:
    """Per link, its ray-cast surface samples in its frame, shape (m, 3)."""
    per_link = []
    for column, link in enumerate(links):
        pos, rot = link_frame(client_id, body, link)
        lo, hi = p.getAABB(body, link, physicsClientId=client_id)
        centre_w = 0.5 * (np.asarray(lo) + np.asarray(hi))
        half = 0.5 * float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) + spacing
        centre = rot.T @ (centre_w - pos)
        ticks = np.arange(-half, half + 1e-12, spacing)
        u, v = (g.ravel() for g in np.meshgrid(ticks, ticks, indexing="ij"))
        starts_l, ends_l = [], []
        for axis in range(3):
            a, b = [k for k in range(3) if k != axis]
            for sign in (-1.0, 1.0):
                origin = np.zeros((len(u), 3))
                origin[:, a], origin[:, b], origin[:, axis] = u, v, sign * half
                end = origin.copy()
                end[:, axis] = -sign * half
                starts_l.append(origin + centre)
                ends_l.append(end + centre)
        ray_from = np.concatenate(starts_l) @ rot.T + pos
        ray_to = np.concatenate(ends_l) @ rot.T + pos
        hits = []
        for k in range(0, len(ray_from), _MAX_RAYS):
            hits.extend(p.rayTestBatch(ray_from[k:k + _MAX_RAYS].tolist(),
                                       ray_to[k:k + _MAX_RAYS].tolist(),
                                       physicsClientId=client_id))
        world = np.array([h[3] for h in hits if h[0] == body and h[1] == link], dtype=float)
        if len(world) == 0:
            raise RuntimeError(f"no ray hit tactile link {link} of body {body} in the clone")
        points = (world - pos) @ rot
        _, keep = np.unique(np.floor(points / (0.5 * spacing)).astype(np.int64), axis=0,
                            return_index=True)
        points = points[np.sort(keep)]
        per_link.append(points)
    return per_link


def _hierarchy(per_link: list[np.ndarray], patch_size: float) -> LinkSamples:
    """Group each link's samples into fine and coarse patches."""
    local, link_of, fine_groups, fine_links, coarse_groups, coarse_links = [], [], [], [], [], []
    n_samples = n_fine = 0
    for column, points in enumerate(per_link):
        for coarse in _group(points, 3.0 * patch_size):
            members = []
            for fine in _group(points[coarse], patch_size):
                idx = coarse[fine]
                local.append(points[idx])
                link_of.append(np.full(len(idx), column))
                members.append(n_samples + np.arange(len(idx)))
                n_samples += len(idx)
            fine_groups.extend(members)
            fine_links.extend([column] * len(members))
            coarse_groups.append(n_fine + np.arange(len(members)))
            coarse_links.append(column)
            n_fine += len(members)
    local_a = np.concatenate(local)
    fine_p = _patches(fine_groups, local_a, fine_links)
    coarse_samples = [np.concatenate([fine_groups[j] for j in g]) for g in coarse_groups]
    coarse_p = _patches(coarse_samples, local_a, coarse_links)
    coarse_p = Patches(np.concatenate([[0], np.cumsum([len(g) for g in coarse_groups])]),
                       coarse_p.link, coarse_p.local_centre, coarse_p.radius)
    return LinkSamples(local_a, np.concatenate(link_of), fine_p, coarse_p)


class FieldMeasurement:
    """The clone's virtual measurements from its distance field (same interface).

    Implements :class:`emds_lab.estimation.measurement.MeasurementModel`.

    Parameters
    ----------
    clone : CloneWorld
        Gives the physics client, the object's collision shape and spec, the
        query body and links, the table height and the query distance.
    field_spacing, sample_spacing, patch_size : float, optional
        Grid spacing of the object's field, spacing of the link samples, fine
        patch size (m); default the clone's ``CloneConfig``.
    """

    def __init__(self, clone, field_spacing: float | None = None,
                 sample_spacing: float | None = None, patch_size: float | None = None) -> None:
        cfg = clone.config
        field_spacing = float(field_spacing or cfg.field_spacing)
        sample_spacing = float(sample_spacing or cfg.sample_spacing)
        patch_size = float(patch_size or cfg.patch_size)
        self.clone = clone
        self.link_names = clone.link_names
        self.query_distance = clone.query_distance
        self.table_height = clone.table_height
        cid = clone.client_id
        self._body, self._links = clone._query_body, list(clone._query_links)
        self.samples = link_samples(cid, self._body, self._links, sample_spacing, patch_size)
        pad = self.query_distance + 2.0 * field_spacing
        self.field = object_field(cid, clone.shape, clone.object_spec, field_spacing, pad)
        s = self.samples
        self._world = np.zeros_like(s.local)
        self._fine_world = np.zeros_like(s.fine.local_centre)
        self._coarse_world = np.zeros_like(s.coarse.local_centre)
        counts = np.bincount(s.coarse.link, minlength=len(self._links))
        self._link_coarse_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._sync_samples()

    def sync(self, q_all: np.ndarray) -> None:
        """Copy the robot's joint positions, shape (n_dof,), into the clone; move the samples."""
        self.clone.sync(q_all)
        self._sync_samples()

    def _sync_samples(self) -> None:
        s = self.samples
        for column, link in enumerate(self._links):
            pos, rot = link_frame(self.clone.client_id, self._body, link)
            for local, world, of in ((s.local, self._world, s.link_of_sample),
                                     (s.fine.local_centre, self._fine_world, s.fine.link),
                                     (s.coarse.local_centre, self._coarse_world, s.coarse.link)):
                mask = of == column
                world[mask] = local[mask] @ rot.T + pos

    def reachable(self, particles: np.ndarray) -> np.ndarray:
        """The clone's exact bounding-sphere test, shape (n,)."""
        return self.clone.reachable(particles)

    def measure(self, particles: np.ndarray, reach: np.ndarray | None = None,
                saturate: np.ndarray | None = None) -> VirtualMeasurement:
        """Predict the tactile contacts of every particle pose.

        Parameters
        ----------
        particles : array, shape (n_particles, 3) or (n_particles, 4)
            ``(x, y, yaw)`` or ``(x, y, yaw, dz)``: the object frame at
            ``(x, y, table_height + dz)``, rotated by ``yaw`` about z.
        reach : array, shape (n_links,), optional
            Per link, the largest distance reported (m, at most
            ``query_distance``; default ``query_distance``): farther is ``inf``.
        saturate : array, shape (n_links,), optional
            Per link, a depth (m) past which the exact distance does not
            matter: the search of a link stops at the first sample at or
            below it (that sample's distance, position and normal are reported).

        Returns
        -------
        VirtualMeasurement
        """
        from emds_lab.sim._field_kernel import closest_samples

        particles = np.asarray(particles, dtype=float)
        if particles.ndim != 2 or particles.shape[1] not in (3, 4):
            raise ValueError(f"particles must have shape (n, 3) or (n, 4), got {particles.shape}")
        n, n_links = len(particles), len(self.link_names)
        reach = link_reach(reach, n_links, self.query_distance)
        saturate = (np.full(n_links, -np.inf) if saturate is None
                    else np.minimum(np.asarray(saturate, dtype=float), reach))
        distance = np.full((n, n_links), np.inf)
        point_on_link = np.full((n, n_links, 3), np.nan)
        normal = np.full((n, n_links, 3), np.nan)
        evaluated = self.clone.reachable(particles)
        index = np.flatnonzero(evaluated)
        if index.size == 0:
            return VirtualMeasurement(distance, point_on_link, normal, evaluated)
        sub = particles[index]
        poses = np.column_stack([sub[:, :3], particle_heights(sub, self.table_height)])
        sub_distance = np.empty((len(sub), n_links))
        best = np.empty((len(sub), n_links), dtype=np.int64)
        s, field = self.samples, self.field
        closest_samples(poses, self._world, s.fine.start, self._fine_world, s.fine.radius,
                        s.coarse.start, self._coarse_world, s.coarse.radius,
                        self._link_coarse_start, field.distance, field.origin, field.spacing,
                        field.pad, reach, saturate, sub_distance, best)
        k, cols = np.nonzero(best >= 0)
        rows, j = index[k], best[k, cols]
        distance[rows, cols] = sub_distance[k, cols]
        point_on_link[rows, cols] = self._world[j]
        cos, sin = np.cos(sub[k, 2]), np.sin(sub[k, 2])
        d = self._world[j] - poses[k][:, [0, 1, 3]]
        local = np.column_stack([cos * d[:, 0] + sin * d[:, 1], cos * d[:, 1] - sin * d[:, 0],
                                 d[:, 2]])
        n_obj = field.normal_at(local)
        normal[rows, cols] = np.column_stack([cos * n_obj[:, 0] - sin * n_obj[:, 1],
                                              sin * n_obj[:, 0] + cos * n_obj[:, 1],
                                              n_obj[:, 2]])
        return VirtualMeasurement(distance, point_on_link, normal, evaluated)

    def close(self) -> None:
        """Disconnect the clone."""
        self.clone.close()


MEASUREMENTS = ("field", "live")


def measurement_model(clone, kind: str = "field"):
    """The particle filter's measurement model on ``clone``.

    Parameters
    ----------
    clone : CloneWorld
    kind : {"field", "live"}
        ``live``: the clone itself (one ``getClosestPoints`` query per
        particle); ``field``: :class:`FieldMeasurement` on it.

    Raises
    ------
    ValueError
        For any other ``kind`` (the message names ``estimator.measurement``).
    """
    if kind == "live":
        return clone
    if kind == "field":
        return FieldMeasurement(clone)
    raise ValueError(f"estimator.measurement={kind!r}; expected one of {list(MEASUREMENTS)}")
