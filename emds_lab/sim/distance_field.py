"""The distance field of an object: signed distance and normal on a grid in its frame.

:func:`object_field` builds it in the clone's PyBullet client: a regular grid in the
object frame over the object's bounding box plus a pad; at each node a point sphere is
queried against the object's collision shape with ``getClosestPoints`` (signed distance
and the normal object -> node). Built once per object shape and grid, kept in memory and
in an ``.npz`` cache (``$EMDS_LAB_CACHE`` or ``~/.cache/emds_lab``, read with
``allow_pickle=False``). :class:`emds_lab.sim.clone_field.FieldMeasurement` interpolates it.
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
from emds_lab.sim.objects import ObjectSpec

logger = logging.getLogger(__name__)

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
    stem = "".join(c if c.isalnum() or c in "_-" else "_" for c in spec.name)[:64]  # a file name
    return root / "fields" / f"{stem}-{hashlib.sha256(key).hexdigest()[:16]}.npz"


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
