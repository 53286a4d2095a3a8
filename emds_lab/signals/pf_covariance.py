r"""s-source from the particle filter's uncertainty about the object's position.

The paper (Sec. IV) uses "the norm of the covariance matrix of the object's
position estimate" as the external signal. Here the norm is taken of the 2x2
covariance :math:`\Sigma` of the position (x, y) and expressed as a length
relative to the prior's:

* ``"max_eig"`` (default): :math:`s = \sqrt{\lambda_{max}(\Sigma)} / \ell` -
  the 1-sigma extent of the belief along its most uncertain direction, in
  metres, divided by :math:`\ell`;
* ``"trace_sqrt"``: :math:`s = \sqrt{\mathrm{tr}(\Sigma)/2} / \ell` - the RMS
  1-sigma extent over both axes;
* ``"fro"``: :math:`s = \sqrt{\lVert\Sigma\rVert_F / \sqrt 2} / \ell` - the
  Frobenius norm, taken to a length.

All three equal :math:`\sigma/\ell` for an isotropic :math:`\Sigma = \sigma^2 I`.
The default scale :math:`\ell = 0.1/\sqrt 3` m is the 1-sigma of the uniform
prior on [-0.1, 0.1] m, so the prior gives s = 1 and a filter converged to
about 1 cm gives s ~ 0.17; an :math:`h_s` learned as in the paper's Fig. 4
(h rising when s < 0.2) then switches to grasping once the position is known
to about a centimetre - the paper's 1.5 cm success threshold. ``max_eig`` is
the default because it stays large while the belief is a long thin ridge
(one contact on a long object side), when grasping would still be premature.
"""

from __future__ import annotations

import numpy as np

from emds_lab.types import Belief, Observation

NORMS = ("max_eig", "trace_sqrt", "fro")
#: 1-sigma (m) of a uniform distribution on [-0.1, 0.1] m, the paper's prior box.
PRIOR_SIGMA = 0.1 / np.sqrt(3.0)


def covariance_length(covariance_xy: np.ndarray, norm: str = "max_eig") -> float:
    """A length (m) summarising a 2x2 position covariance (see module doc).

    Parameters
    ----------
    covariance_xy : array, shape (2, 2)
    norm : {"max_eig", "trace_sqrt", "fro"}

    Returns
    -------
    length : float
        Metres, >= 0.
    """
    cov = 0.5 * (covariance_xy + covariance_xy.T)
    if norm == "max_eig":
        value = float(np.linalg.eigvalsh(cov)[-1])
    elif norm == "trace_sqrt":
        value = float(np.trace(cov)) / 2.0
    elif norm == "fro":
        value = float(np.linalg.norm(cov, "fro")) / np.sqrt(2.0)
    else:
        raise ValueError(f"signal.norm={norm!r}; expected one of {list(NORMS)}")
    return float(np.sqrt(max(value, 0.0)))


class PFCovarianceSignal:
    """s = uncertainty of the estimated object position, prior ~ 1, converged ~ 0.

    Implements :class:`emds_lab.types.Signal` with ``dim = 1``.

    Parameters
    ----------
    norm : {"max_eig", "trace_sqrt", "fro"}
        How the 2x2 covariance becomes one number (module doc).
    scale : float
        Length (m) that maps to s = 1; default the prior's 1-sigma 0.1/sqrt(3).
    """

    dim = 1

    def __init__(self, norm: str = "max_eig", scale: float = PRIOR_SIGMA) -> None:
        if norm not in NORMS:
            raise ValueError(f"signal.norm={norm!r}; expected one of {list(NORMS)}")
        if not scale > 0.0:
            raise ValueError(f"signal.scale must be > 0 (metres), got {scale!r}")
        self.norm = norm
        self.scale = float(scale)
        self._last_key: tuple[float, ...] | None = None
        self._last_s = 0.0

    def reset(self) -> None:
        """Nothing to reset: s is a function of the current belief only."""

    def update(
        self, t: float, observation: Observation | None, belief: Belief | None
    ) -> np.ndarray:
        """Return s, shape (1,).

        Parameters
        ----------
        t : float
        observation : Observation or None
            Not used.
        belief : Belief
            The estimator's current belief (its ``covariance[:2, :2]`` is used).

        Raises
        ------
        ValueError
            If ``belief`` is None: this s-source needs an estimator in the loop.
        """
        if belief is None:
            raise ValueError(
                "signal pf_covariance needs the estimator's belief, got None; configure an "
                "estimator (e.g. estimator=particle_filter) for this task"
            )
        cov = np.asarray(belief.covariance)
        key = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        if key != self._last_key:  # the belief changes only at a filter update
            self._last_key = key
            self._last_s = covariance_length(cov[:2, :2], self.norm) / self.scale
        return np.array([self._last_s])
