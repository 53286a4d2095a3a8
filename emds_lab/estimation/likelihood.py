r"""Tactile likelihood of a particle's object pose.

For particle :math:`i` and tactile link :math:`l` the measurement model gives
the signed distance :math:`d_{il}` (``inf`` beyond the query distance :math:`D`),
the link's point closest to the object :math:`p_{il}` (where the link's skin
would feel it) and the normal :math:`n_{il}` (object -> link). The sensors give,
per link, contact or not
(:math:`o_l`), and for contacts the mean position :math:`\hat p_l` and normal
:math:`\hat n_l`. The log-likelihood is a sum over links:

.. math::

    \log \ell_i = \sum_{l:\,o_l=1} c_{il} \;-\; \sum_{l:\,o_l=0} \lambda_{free}\,
        \mathrm{clip}\!\left(\frac{m - d_{il}}{w}, 0, 1\right)

with, for a sensed contact,

.. math::

    c_{il} = -\frac{d_{il}^2}{2\sigma_d^2}
             -\frac{\min(\lVert\hat p_l - p_{il}\rVert, e_p)^2}{2\sigma_p^2}
             -\frac{1 - \hat n_l \cdot n_{il}}{\sigma_n^2}

(:math:`1-\cos\theta \approx \theta^2/2`, so :math:`\sigma_n` is an angle std
in radians) when the model found the object within :math:`D` of the link
(:math:`d_{il}` is clipped to :math:`[-D, D]`), and the floor
:math:`c_{min} = -D^2/(2\sigma_d^2) - e_p^2/(2\sigma_p^2) - 2/\sigma_n^2` (every
term at its worst) when it did not. So:

* a predicted contact that matches a sensed one (distance near 0, same place,
  same normal) scores near 0, the best possible;
* a sensed contact the particle cannot explain gets the floor;
* a particle predicting contact or penetration (:math:`d_{il} < m`) on a link
  that senses nothing loses up to :math:`\lambda_{free}` - this depletes the
  particles where the hand has passed, and makes the robot search elsewhere;
* links that sense nothing and are far from the particle's object
  (:math:`d_{il} \ge m`) are neutral (0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emds_lab.estimation.measurement import ObservedLinks, VirtualMeasurement


@dataclass(frozen=True)
class LikelihoodParams:
    """Parameters of the tactile likelihood (see the module docstring).

    Attributes
    ----------
    sigma_distance : float
        :math:`\\sigma_d`, metres: std of the predicted distance at a sensed contact.
    sigma_position : float
        :math:`\\sigma_p`, metres: std of the contact position.
    position_clip : float
        :math:`e_p`, metres: position errors are clipped here.
    sigma_normal : float
        :math:`\\sigma_n`, radians: std of the normal's angle.
    free_penalty : float
        :math:`\\lambda_{free}`: log-penalty for a predicted contact where none is sensed.
    contact_margin : float
        :math:`m`, metres: predicted distances below this count as contact.
    penalty_ramp : float
        :math:`w`, metres: the penalty grows linearly over this depth.
    """

    sigma_distance: float = 0.005
    sigma_position: float = 0.01
    position_clip: float = 0.03
    sigma_normal: float = 0.5
    free_penalty: float = 2.0
    contact_margin: float = 0.001
    penalty_ramp: float = 0.004

    def __post_init__(self) -> None:
        for name in (
            "sigma_distance",
            "sigma_position",
            "position_clip",
            "sigma_normal",
            "penalty_ramp",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"likelihood.{name} must be > 0, got {getattr(self, name)!r}")
        if self.free_penalty < 0.0:
            raise ValueError(f"likelihood.free_penalty must be >= 0, got {self.free_penalty!r}")


def contact_floor(params: LikelihoodParams, query_distance: float) -> float:
    """Log-likelihood of a sensed contact that a particle cannot explain.

    Parameters
    ----------
    params : LikelihoodParams
    query_distance : float
        The measurement model's :math:`D` (m).

    Returns
    -------
    floor : float
        :math:`c_{min}` (<= every matched-contact score).
    """
    return -(
        query_distance**2 / (2.0 * params.sigma_distance**2)
        + params.position_clip**2 / (2.0 * params.sigma_position**2)
        + 2.0 / params.sigma_normal**2
    )


def needed_range(observed: ObservedLinks, params: LikelihoodParams,
                 query_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Per link, the predicted distances that can change :func:`log_likelihood`.

    A sensing link scores distances up to ``query_distance`` (and its
    position and normal). A free link is penalised only for
    ``d < contact_margin`` and the penalty saturates at
    ``d <= contact_margin - penalty_ramp``, so any farther distance (and
    ``inf``) scores 0 and any deeper one the full penalty. A measurement model
    told so may skip most of the hand without changing a log-likelihood.

    Returns
    -------
    saturate : array, shape (n_links,)
        Distances at or below this all score the same (``-inf``: no such level).
    reach : array, shape (n_links,)
        Distances beyond this all score the same as ``inf``.
    """
    free_reach = min(float(params.contact_margin), float(query_distance))
    reach = np.where(observed.in_contact, float(query_distance), free_reach)
    saturate = np.where(observed.in_contact, -np.inf,
                        float(params.contact_margin - params.penalty_ramp))
    return saturate, reach


def log_likelihood(
    predicted: VirtualMeasurement,
    observed: ObservedLinks,
    params: LikelihoodParams,
    query_distance: float,
) -> np.ndarray:
    """Per-particle log-likelihood of the sensed contacts.

    Parameters
    ----------
    predicted : VirtualMeasurement
        Arrays of shape (n_particles, n_links[, 3]).
    observed : ObservedLinks
        Arrays of shape (n_links[, 3]), same link order.
    params : LikelihoodParams
    query_distance : float
        The measurement model's query distance :math:`D` (m).

    Returns
    -------
    log_l : array, shape (n_particles,)
        Each value <= 0.
    """
    distance = predicted.distance
    n_particles, n_links = distance.shape
    if observed.in_contact.shape != (n_links,):
        raise ValueError(
            f"observed contacts cover {observed.in_contact.shape[0]} links, "
            f"the measurement model {n_links}"
        )
    log_l = np.zeros(n_particles)

    free = ~observed.in_contact
    if np.any(free):
        depth = (params.contact_margin - distance[:, free]) / params.penalty_ramp
        log_l -= params.free_penalty * np.clip(depth, 0.0, 1.0).sum(axis=1)

    touched = np.flatnonzero(observed.in_contact)
    if touched.size:
        d = distance[:, touched]
        found = np.isfinite(d)
        d_clip = np.clip(np.where(found, d, query_distance), -query_distance, query_distance)
        offset = predicted.point_on_link[:, touched] - observed.position[touched]
        err = np.linalg.norm(offset, axis=2)
        err = np.minimum(np.where(found, err, params.position_clip), params.position_clip)
        cos = np.einsum("nlk,lk->nl", predicted.normal[:, touched], observed.normal[touched])
        cos = np.where(found, cos, -1.0)
        score = -(
            d_clip**2 / (2.0 * params.sigma_distance**2)
            + err**2 / (2.0 * params.sigma_position**2)
            + (1.0 - cos) / params.sigma_normal**2
        )
        log_l += score.sum(axis=1)
    return log_l
