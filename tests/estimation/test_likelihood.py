"""The tactile likelihood: rewards matching contacts, penalises unsensed penetration."""

import numpy as np
import pytest

from emds_lab.estimation.likelihood import LikelihoodParams, contact_floor, log_likelihood
from emds_lab.estimation.measurement import VirtualMeasurement, aggregate_contacts
from emds_lab.types import Contact

LINKS = ("palm", "index_distal")
D = 0.02


def _predicted(distances, points=None, normals=None):
    """Predictions for particles x links; NaN geometry where nothing was found."""
    d = np.asarray(distances, dtype=float)
    n, k = d.shape
    pts = np.full((n, k, 3), np.nan) if points is None else np.asarray(points, dtype=float)
    nrm = np.full((n, k, 3), np.nan) if normals is None else np.asarray(normals, dtype=float)
    return VirtualMeasurement(d, pts, nrm, np.ones(n, dtype=bool))


def test_penetration_where_nothing_is_sensed_is_penalised():
    params = LikelihoodParams()
    observed = aggregate_contacts([], LINKS)
    # particle 0: far from both links; 1: index 1 cm away; 2: index penetrating 3 mm;
    # 3: both penetrating 1 cm
    pred = _predicted([[np.inf, np.inf], [np.inf, 0.01], [np.inf, -0.003], [-0.01, -0.01]])
    log_l = log_likelihood(pred, observed, params, D)
    assert log_l[0] == 0.0 and log_l[1] == 0.0  # far links are neutral
    assert log_l[2] == pytest.approx(-params.free_penalty * (0.001 + 0.003) / 0.004)
    assert log_l[3] == pytest.approx(-2 * params.free_penalty)
    assert log_l[3] < log_l[2] < log_l[1]


def test_matching_contact_beats_offset_and_missing_ones():
    params = LikelihoodParams()
    sensed = Contact("index_distal", np.array([0.5, 0.0, 0.7]), np.array([-1.0, 0.0, 0.0]), 1.0)
    observed = aggregate_contacts([sensed], LINKS)
    points = np.full((4, 2, 3), np.nan)
    normals = np.full((4, 2, 3), np.nan)
    points[0, 1], normals[0, 1] = [0.5, 0.0, 0.7], [-1.0, 0.0, 0.0]  # exact match
    points[1, 1], normals[1, 1] = [0.5, 0.015, 0.7], [-1.0, 0.0, 0.0]  # 1.5 cm off
    points[2, 1], normals[2, 1] = [0.5, 0.0, 0.7], [0.0, 1.0, 0.0]  # wrong normal
    pred = _predicted([[np.inf, 0.0], [np.inf, 0.0], [np.inf, 0.0], [np.inf, np.inf]],
                      points, normals)
    log_l = log_likelihood(pred, observed, params, D)
    assert log_l[0] == pytest.approx(0.0)
    assert log_l[0] > log_l[1] > log_l[3]
    assert log_l[0] > log_l[2] > log_l[3]
    assert log_l[3] == pytest.approx(contact_floor(params, D))


def test_contacts_are_aggregated_per_link_and_filtered():
    contacts = [
        Contact("palm", np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 1.0),
        Contact("palm", np.array([0.0, 0.2, 1.0]), np.array([0.0, 1.0, 0.0]), 3.0),
        Contact("index_distal", np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 1.0]), 1.0),
        Contact("not_tactile", np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 1.0),
    ]
    obs = aggregate_contacts(contacts, LINKS, ignore_below_z=0.5)
    assert obs.in_contact.tolist() == [True, False]  # the low contact is dropped
    assert obs.position[0] == pytest.approx([0.0, 0.15, 1.0])
    assert obs.normal[0] == pytest.approx(np.array([1.0, 3.0, 0.0]) / np.sqrt(10))
    assert aggregate_contacts(contacts, LINKS, min_force=2.0).in_contact.tolist() == [True, False]


def test_invalid_parameters_are_named():
    with pytest.raises(ValueError, match="sigma_position"):
        LikelihoodParams(sigma_position=0.0)
