"""Surface samples of the tactile links, cast by rays in the clone, grouped into patches.

:func:`link_samples` casts a ``rayTestBatch`` grid at each link of the clone's query body
along the link's six axis directions; the hits are stored in the link's frame and grouped
into fine patches of about ``patch_size`` and coarse patches of three times that
(:class:`LinkSamples`), so that :class:`emds_lab.sim.clone_field.FieldMeasurement` can skip
whole patches in its closest-sample search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

_MAX_RAYS = 16000  # below pybullet's MAX_RAY_INTERSECTION_BATCH_SIZE (16384)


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
