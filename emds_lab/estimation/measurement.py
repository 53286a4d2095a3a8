"""What the particle filter compares: predicted (virtual) and observed contacts.

A *measurement model* (the cloned PyBullet world, :class:`emds_lab.sim.clone.CloneWorld`)
predicts, for every particle pose and every tactile link, the signed distance
between link and object and the closest points; :func:`aggregate_contacts` turns
the sensed :class:`~emds_lab.types.Contact` list into one observation per link.
Both use the same link order, the model's ``link_names``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from emds_lab.types import Contact


@dataclass
class VirtualMeasurement:
    """Predicted contact geometry for every particle and tactile link.

    Attributes
    ----------
    distance : array, shape (n_particles, n_links)
        Signed distance link-object in metres (negative = penetration);
        ``inf`` where nothing lies within the model's query distance.
    point_on_link : array, shape (n_particles, n_links, 3)
        World position of the link's point closest to the object - where a
        tactile skin on the link would sense the contact (NaN where
        ``distance`` is inf).
    normal : array, shape (n_particles, n_links, 3)
        Unit normal pointing from the object towards the link (NaN where
        ``distance`` is inf); same convention as :class:`~emds_lab.types.Contact`.
    evaluated : array of bool, shape (n_particles,)
        False for particles skipped by the bounding-sphere test (their rows are
        exactly what a query would have returned: all inf).
    """

    distance: np.ndarray
    point_on_link: np.ndarray
    normal: np.ndarray
    evaluated: np.ndarray

    @property
    def n_evaluated(self) -> int:
        """Number of particles that needed a collision query."""
        return int(np.count_nonzero(self.evaluated))


@runtime_checkable
class MeasurementModel(Protocol):
    """Predicts tactile contacts for candidate object poses.

    Attributes
    ----------
    link_names : tuple of str
        Tactile links, in the column order of :class:`VirtualMeasurement`.
    query_distance : float
        Largest distance (m) reported; farther pairs give ``inf``.
    """

    link_names: tuple[str, ...]
    query_distance: float

    def sync(self, q_all: np.ndarray) -> None:
        """Copy the robot's joint positions, shape (n_joints,), into the model."""
        ...

    def measure(self, particles: np.ndarray, reach: np.ndarray | None = None,
                saturate: np.ndarray | None = None) -> VirtualMeasurement:
        """Predict contacts for particles, shape (n_particles, 3) = (x, y, yaw).

        ``reach``, shape (n_links,), optional: per link the largest distance
        reported (farther is ``inf``); default (and cap) ``query_distance``.
        ``saturate``, shape (n_links,), optional: per link, a distance at or
        below which the model may report any value at or below it (a model
        may ignore it and stay exact). A 4-DOF filter passes particles of
        shape (n_particles, 4) = (x, y, yaw, dz).
        """
        ...


def link_reach(reach: np.ndarray | None, n_links: int, query_distance: float) -> np.ndarray:
    """Per-link reach, shape (n_links,): default ``query_distance``, capped by it.

    Raises
    ------
    ValueError
        If ``reach`` does not have one value per link.
    """
    if reach is None:
        return np.full(n_links, float(query_distance))
    reach = np.asarray(reach, dtype=float)
    if reach.shape != (n_links,):
        raise ValueError(f"reach must have one value per tactile link ({n_links}), "
                         f"got shape {reach.shape}")
    return np.minimum(reach, float(query_distance))


@dataclass
class ObservedLinks:
    """The sensed contacts, one aggregate per tactile link.

    Attributes
    ----------
    in_contact : array of bool, shape (n_links,)
    position : array, shape (n_links, 3)
        Force-weighted mean contact position (NaN where not in contact).
    normal : array, shape (n_links, 3)
        Normalised mean contact normal, object -> link (NaN where not in contact).
    """

    in_contact: np.ndarray
    position: np.ndarray
    normal: np.ndarray


def aggregate_contacts(
    contacts: Sequence[Contact],
    link_names: Sequence[str],
    min_force: float = 0.0,
    ignore_below_z: float | None = None,
) -> ObservedLinks:
    """Reduce a list of sensed contacts to one observation per tactile link.

    Contacts on links not in ``link_names`` are ignored; so are contacts with
    ``force < min_force`` and, when ``ignore_below_z`` is set, contacts whose
    position lies below that height (e.g. touches of the table top, which the
    object-only clone cannot explain).

    Parameters
    ----------
    contacts : sequence of Contact
    link_names : sequence of str, length n_links
    min_force : float
        Smallest normal force (N) that counts as a contact.
    ignore_below_z : float or None
        Height (m) below which contacts are dropped.

    Returns
    -------
    observed : ObservedLinks
    """
    index = {name: i for i, name in enumerate(link_names)}
    n_links = len(link_names)
    weight = np.zeros(n_links)
    position = np.zeros((n_links, 3))
    normal = np.zeros((n_links, 3))
    for contact in contacts:
        i = index.get(contact.link)
        if i is None or contact.force < min_force:
            continue
        if ignore_below_z is not None and contact.position[2] < ignore_below_z:
            continue
        w = max(float(contact.force), 1e-6)
        weight[i] += w
        position[i] += w * np.asarray(contact.position, dtype=float)
        normal[i] += w * np.asarray(contact.normal, dtype=float)
    in_contact = weight > 0.0
    position[in_contact] /= weight[in_contact, None]
    norm = np.linalg.norm(normal, axis=1)
    in_contact &= norm > 1e-12
    normal[in_contact] /= norm[in_contact, None]
    position[~in_contact] = np.nan
    normal[~in_contact] = np.nan
    return ObservedLinks(in_contact=in_contact, position=position, normal=normal)
