"""The EMDS itself: ``xdot = M(x, s) f(x)``.

``M = (1 + h kappa) R(h phi mu_R)`` with ``h = h_s(s)``.
"""

from __future__ import annotations

import numpy as np

from ._arrays import as_activation, as_points, as_signal
from .activation import Activation, ConstantActivation
from .maps import IdentityMap
from .modulation import Modulation
from .original import OriginalDynamics


class EMDS:
    """Externally Modulated Dynamical System.

    The whole model is one line, :meth:`velocity_at_h`: modulation times original dynamics.
    LMDS is the special case ``activation = ConstantActivation(1.0)``; "ignoring the signal"
    is any constant activation.

    Parameters
    ----------
    od : OriginalDynamics
        The stable original dynamics f(x).
    modulation : Modulation, optional
        Defaults to the identity (no reshaping).
    activation : Activation, optional
        h_s(s); defaults to ``ConstantActivation(1.0)`` (LMDS).
    """

    def __init__(
        self,
        od: OriginalDynamics,
        modulation: Modulation | None = None,
        activation: Activation | None = None,
    ) -> None:
        self.od = od
        self.dim = od.dim
        self.modulation = modulation if modulation is not None else Modulation(IdentityMap(od.dim))
        if self.modulation.dim != od.dim:
            raise ValueError(
                f"modulation has dimension {self.modulation.dim} but the original dynamics "
                f"have dimension {od.dim}"
            )
        self.activation = activation if activation is not None else ConstantActivation(1.0)

    @property
    def attractor(self) -> np.ndarray:
        return self.od.attractor

    def h(self, s: np.ndarray | float) -> np.ndarray | float:
        """h_s(s) in [0, 1]."""
        return self.activation(s)

    def matrix(self, x: np.ndarray, s: np.ndarray | float) -> np.ndarray:
        """M(x, s), shape (d, d) or (n, d, d)."""
        X, single = as_points(x, self.dim)
        H = as_activation(self._activation_batch(s, X.shape[0]), X.shape[0])
        M = self.modulation.matrix_checked(X, H, self.od.attractor)
        return M[0] if single else M

    def velocity(self, x: np.ndarray, s: np.ndarray | float) -> np.ndarray:
        """xdot = M(x, s) f(x).

        Parameters
        ----------
        x : array, shape (d,) or (n, d)
        s : float, array (m,) (shared by all points) or (n, m)

        Returns
        -------
        xdot : array, same shape as x
        """
        X, single = as_points(x, self.dim)
        V = self.velocity_at_h(X, self._activation_batch(s, X.shape[0]))
        return V[0] if single else V

    def velocity_at_h(self, x: np.ndarray, h: np.ndarray | float) -> np.ndarray:
        """xdot = M(x, h) f(x) with the activation h (float or (n,)) given directly.

        M is applied to f(x) without being built (:meth:`Modulation.apply`); the result
        equals :meth:`velocity_at_h_general` up to rounding (tests/ds/test_fast_path.py).
        """
        X, single = as_points(x, self.dim)
        V = self.modulation.apply(X, as_activation(h, X.shape[0]), self.od.attractor, self.od(X))
        return V[0] if single else V

    def velocity_general(self, x: np.ndarray, s: np.ndarray | float) -> np.ndarray:
        """:meth:`velocity` by the general path: build M(x, s), then multiply (the
        reference the fast path is tested and benchmarked against)."""
        X, single = as_points(x, self.dim)
        V = self.velocity_at_h_general(X, self._activation_batch_general(s, X.shape[0]))
        return V[0] if single else V

    def velocity_at_h_general(self, x: np.ndarray, h: np.ndarray | float) -> np.ndarray:
        """:meth:`velocity_at_h` by the general path: ``einsum(M(x, h), f(x))``."""
        X, single = as_points(x, self.dim)
        F = self.od(X)
        M = self.modulation.matrix_checked(X, as_activation(h, X.shape[0]), self.od.attractor)
        V = np.einsum("nij,nj->ni", M, F)
        return V[0] if single else V

    def _activation_batch(self, s: np.ndarray | float, n: int) -> np.ndarray | float:
        if isinstance(s, (float, int)) or (isinstance(s, np.ndarray) and s.ndim == 0):
            return float(self.activation(float(s)))  # one value shared by all n points
        return self._activation_batch_general(s, n)

    def _activation_batch_general(self, s: np.ndarray | float, n: int) -> np.ndarray:
        S = as_signal(s, n)
        if S.shape[0] > 1 and np.all(S == S[0]):
            return np.full(n, float(self.activation(S[0])))
        return np.atleast_1d(np.asarray(self.activation(S), dtype=float))

