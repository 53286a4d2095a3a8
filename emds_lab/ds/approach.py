"""A programmed 3-D reshaping map: the grasp approach from above (Experiment 1).

The original dynamics reach straight for the attractor ``x*``. The map rotates that
velocity inside the vertical plane through the hand and the attractor so that the hand

1. climbs while it is lower than ``clearance`` above the attractor and not yet above it,
2. travels horizontally at that height,
3. descends onto the attractor once it is within ``descent_radius`` of the vertical line
   through it (where the map leaves the original dynamics unchanged).

With ``r = x - x*`` (the map is meant for ``relative_to_attractor=True``), horizontal
distance ``rho = |r_xy|`` and height ``z = r_z``, the original velocity ``-A r`` of an
isotropic linear DS has elevation ``theta_f = atan2(-z, rho)``. The desired elevation is
``theta_d = a(rho) theta_f + (1 - a(rho)) c(z) pi/2`` with ``c`` = 1 below
``clearance - climb_band`` and 0 above ``clearance`` (climb or travel), ``a`` = 1 within
``descent_radius`` and 0 beyond ``descent_radius + descent_band`` (descend). The rotation
vector is ``l(rho) (theta_d - theta_f) unit(e_z x r_xy)``: a positive angle about that
axis turns the reaching direction upwards. ``l`` is a bump in ``rho`` (exactly 0 beyond
``radius``), so the map is locally active around the attractor. ``kappa = 0``.

Because M is a rotation, it is full rank everywhere and ``M f = 0`` only where ``f = 0``:
the attractor stays the only equilibrium.
"""

from __future__ import annotations

import numpy as np

from .locality import smoothstep
from .locality import smoothstep_float as _smoothstep


class ApproachFromAboveMap:
    """Rotation field that makes a reaching DS approach its attractor from above.

    Parameters
    ----------
    clearance : float
        Height above the attractor (m) at which the hand travels horizontally.
    climb_band : float
        Height band (m) below ``clearance`` over which climbing blends into travel.
    descent_radius : float
        Horizontal distance (m) from the attractor within which the original dynamics
        (descent onto the attractor) are left unchanged.
    descent_band : float
        Horizontal band (m) beyond ``descent_radius`` over which travel blends into descent.
    radius : float
        Horizontal radius (m) of the locality bump: M = I beyond it.
    inner_radius : float
        Plateau (m) of the bump (l = 1 for ``rho <= inner_radius``).
    """

    dim = 3

    def __init__(self, clearance: float = 0.08, climb_band: float = 0.03,
                 descent_radius: float = 0.01, descent_band: float = 0.02,
                 radius: float = 0.4, inner_radius: float = 0.3) -> None:
        for key, value in (("clearance", clearance), ("climb_band", climb_band),
                           ("descent_band", descent_band), ("radius", radius)):
            if not value > 0.0:
                raise ValueError(f"modulation.{key} must be > 0 (metres), got {value!r}")
        if descent_radius < 0.0:
            raise ValueError(f"modulation.descent_radius must be >= 0 m, got {descent_radius!r}")
        if not 0.0 <= inner_radius < radius:
            raise ValueError(f"modulation.inner_radius must lie in [0, radius={radius}), "
                             f"got {inner_radius!r}")
        self.clearance = float(clearance)
        self.climb_band = float(climb_band)
        self.descent_radius = float(descent_radius)
        self.descent_band = float(descent_band)
        self.radius = float(radius)
        self.inner_radius = float(inner_radius)

    def locality(self, rho: np.ndarray) -> np.ndarray:
        """l(rho) in [0, 1], shape (n,): 1 on the plateau, 0 beyond ``radius``."""
        return 1.0 - smoothstep((rho - self.inner_radius) / (self.radius - self.inner_radius))

    def angle(self, X: np.ndarray) -> np.ndarray:
        """Signed rotation angle (rad, positive = upwards), shape (n,), for X (n, 3) relative
        to the attractor."""
        rho = np.hypot(X[:, 0], X[:, 1])
        z = X[:, 2]
        theta_f = np.arctan2(-z, rho)
        climb = 1.0 - smoothstep((z - (self.clearance - self.climb_band)) / self.climb_band)
        above = 1.0 - smoothstep((rho - self.descent_radius) / self.descent_band)
        theta_d = above * theta_f + (1.0 - above) * climb * (0.5 * np.pi)
        return self.locality(rho) * (theta_d - theta_f)

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotation vectors (n, 3), kappa (n,)) for X (n, 3) relative to the attractor.

        One point (the control loop's case) takes :meth:`_evaluate_one`, the same result
        bit for bit at a fifth of the cost (``tests/ds/test_approach_one_point.py``)."""
        X = np.asarray(X, dtype=float).reshape(-1, 3)
        if X.shape[0] == 1:
            return self._evaluate_one(X)
        return self.evaluate_batch(X)

    def _evaluate_one(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`evaluate_batch` of one point X (1, 3): the two transcendental functions by
        the same numpy calls on the same (1,)-arrays, the rest in float arithmetic, which
        rounds exactly as numpy's elementwise operations do."""
        rho_1 = np.hypot(X[:, 0], X[:, 1])
        theta_1 = np.arctan2(-X[:, 2], rho_1)
        x, y, z = X[0].tolist()
        rho, theta_f = float(rho_1[0]), float(theta_1[0])
        climb = 1.0 - _smoothstep((z - (self.clearance - self.climb_band)) / self.climb_band)
        above = 1.0 - _smoothstep((rho - self.descent_radius) / self.descent_band)
        theta_d = above * theta_f + (1.0 - above) * climb * (0.5 * np.pi)
        local = 1.0 - _smoothstep((rho - self.inner_radius)
                                  / (self.radius - self.inner_radius))
        angle = local * (theta_d - theta_f)
        if rho > 1e-12:
            axis_x, axis_y = -y / rho, x / rho
        else:
            axis_x = axis_y = 0.0
        return np.array([[angle * axis_x, angle * axis_y, angle * 0.0]]), np.zeros(1)

    def evaluate_batch(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`evaluate` by array operations, for any X (n, 3) (the reference of
        :meth:`_evaluate_one`)."""
        rho = np.hypot(X[:, 0], X[:, 1])
        safe = np.where(rho > 1e-12, rho, 1.0)
        # unit(e_z x r_xy) = (-r_y, r_x, 0) / rho; the angle is 0 where rho < descent_radius
        axis = np.column_stack([-X[:, 1] / safe, X[:, 0] / safe, np.zeros(len(X))])
        axis[rho <= 1e-12] = 0.0
        return self.angle(X)[:, None] * axis, np.zeros(len(X))

    def rotation(self, X: np.ndarray) -> np.ndarray:
        """Rotation vectors phi(x) mu_R(x), shape (n, 3)."""
        return self.evaluate(X)[0]

    def speed(self, X: np.ndarray) -> np.ndarray:
        """kappa(x) = 0, shape (n,)."""
        return np.zeros(np.asarray(X).reshape(-1, 3).shape[0])

