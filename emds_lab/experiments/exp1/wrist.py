"""The wrist's yaw for the grasp: turn the hand so its fingers straddle the object.

The hand closes along one line in the palm plane (thumb against index and middle finger,
the hand frame's x axis): a rotation of the hand by pi about the approach axis closes along
the same line (thumb and fingers swap sides), so the hand's grasps repeat every
``HAND_PERIOD = pi`` of wrist yaw. An object declares the line it wants to be grasped
along (``grasp_yaw`` in its own frame, ``conf/object/*.yaml``) and how that line repeats
under its own symmetry (``grasp_period``; pi for a line, pi/2 for a plus sign); a round
object declares none and the wrist never turns for it.

The particle filter estimates the object's yaw; its grasp line in the world is
``yaw + grasp_yaw`` modulo ``grasp_period``. :func:`axial_mean` takes that estimate from
the particles (the circular mean of the angles multiplied by ``2 pi / period``, so that
particles a period apart agree) together with how concentrated they are (the mean resultant
length, 0 for an unknown yaw, 1 when all agree). :func:`nearest_wrist_yaw` picks, among
the wrist yaws giving that line (both periods), the one nearest the wrist's present yaw:
the smallest turn. :func:`turn_weight` blends it in only where it matters, near the object
and once the grasp is under way (module doc of :mod:`.search_grasp`).

Pure numpy; angles in radians.
"""

from __future__ import annotations

import math

import numpy as np

from emds_lab.ds.locality import smoothstep

#: The hand's own symmetry: a half turn about the approach axis closes along the same line.
HAND_PERIOD = math.pi


def wrap(angle: float, period: float = 2.0 * math.pi) -> float:
    """``angle`` wrapped into [-period / 2, period / 2)."""
    return float((angle + 0.5 * period) % period - 0.5 * period)


def axial_mean(angles: np.ndarray, weights: np.ndarray, period: float) -> tuple[float, float]:
    """Weighted mean of angles known only modulo ``period``, and its concentration.

    Parameters
    ----------
    angles : array, shape (n,)
    weights : array, shape (n,)
        Non-negative (need not sum to 1).
    period : float
        The angles' period (rad), e.g. pi for lines.

    Returns
    -------
    mean : float
        In [-period / 2, period / 2); 0 when the weights are all zero.
    concentration : float
        Mean resultant length in [0, 1] of the angles times ``2 pi / period``.
    """
    n = 2.0 * math.pi / period
    w = np.asarray(weights, dtype=float)
    total = float(w.sum())
    if not total > 0.0:
        return 0.0, 0.0
    c = float(w @ np.cos(n * np.asarray(angles, dtype=float))) / total
    s = float(w @ np.sin(n * np.asarray(angles, dtype=float))) / total
    return wrap(math.atan2(s, c) / n, period), min(1.0, math.hypot(c, s))


def nearest_wrist_yaw(line_yaw: float, current: float, period: float,
                      hand_period: float = HAND_PERIOD) -> float:
    """The wrist yaw closest to ``current`` whose closing line is ``line_yaw``.

    The candidates are ``line_yaw + i period + j hand_period`` (integers i, j): the
    object's symmetry and the hand's.

    Parameters
    ----------
    line_yaw : float
        Wanted angle of the hand's closing line, measured like the wrist yaw (rad).
    current : float
        The wrist's present yaw (rad).
    period, hand_period : float
        Periods (rad) of the object's grasp line and of the hand.
    """
    best = None
    for shift in (0.0, hand_period):
        candidate = current + wrap(line_yaw + shift - current, period)
        if best is None or abs(candidate - current) < abs(best - current) - 1e-12:
            best = candidate
    return float(best)


def turn_weight(h: float, distance: float, concentration: float, near: float,
                far: float) -> float:
    """How much of the turn to the estimated grasp line the wrist makes, in [0, 1].

    ``S(2 h) S(2 concentration) (1 - S((distance - near) / (far - near)))`` with ``S`` the
    smoothstep: nothing while the hand searches (h = 0), or the filter does not know the
    yaw (concentration 0), or the hand is farther than ``far`` from the attractor
    (horizontally, m); all of it once the modulation dominates (h >= 1/2), the yaw is
    known (concentration >= 1/2: a circular std of the yaw of at most
    ``sqrt(-2 ln 1/2) / 2 = 0.59`` rad for a line) and the hand is within ``near``. A
    partial weight would leave the fingers at a wrong angle, hence the gates saturate.
    """
    def s(v: float) -> float:
        return float(smoothstep(np.array([v]))[0])

    return s(2.0 * h) * s(2.0 * concentration) * (1.0 - s((distance - near) / (far - near)))
