"""Vectorised virtual measurements from distance data computed by the cloned world.

:class:`FieldMeasurement` answers the same question as
:meth:`emds_lab.sim.clone.CloneWorld.measure` - per particle pose and tactile
link: signed distance, the link's closest point and the normal - with compiled
array code instead of one ``getClosestPoints`` call per particle. Everything it knows
comes from the clone's PyBullet client:

* the object's **distance field** (:func:`emds_lab.sim.distance_field.object_field`):
  signed distance and normal on a regular grid in the object frame, queried from the
  object's collision shape with ``getClosestPoints``, built once per object shape and
  grid and cached;
* the tactile links' **surface samples**
  (:func:`emds_lab.sim.surface_samples.link_samples`): the hits of rays cast at each link
  of the clone's query body, stored in the link's frame and grouped into fine patches of
  about ``patch_size`` and coarse patches of three times that.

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

import numpy as np

from emds_lab.estimation.measurement import VirtualMeasurement, link_reach
from emds_lab.sim.clone import particle_heights
from emds_lab.sim.distance_field import object_field
from emds_lab.sim.surface_samples import link_frame, link_samples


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
