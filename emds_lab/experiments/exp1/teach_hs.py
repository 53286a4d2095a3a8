"""Teaching h_s for Experiment 1: a teacher moves a slider h while the task runs.

Headless runs use :class:`ScriptedTeacher`: it reads the particle spread the way a
person watching the particles would (h rises as the cloud shrinks from a few centimetres
to about one), with a first-order lag and slider noise. With ``world.gui=true`` a real
slider (``p.addUserDebugParameter``) replaces it. The loop runs with ``h`` = the
teacher's value; the ``(s, h)`` pairs recorded every ``sample_period_s`` where the slider had
settled (:func:`settled_samples`) are saved with
:func:`~emds_lab.learning.activation_learning.save_activation_samples`, the GP
activation is fitted from them and drawn like the paper's Fig. 4.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.learning.activation_learning import (
    fit_activation_from_samples,
    save_activation_samples,
)
from emds_lab.tasks.loop import LoopParts, Step, Trajectory
from emds_lab.types import Belief

from .schemas import TeacherConfig
from .search_grasp import SearchGraspTask

log = logging.getLogger(__name__)


def particle_spread(belief: Belief) -> float:
    """1-sigma extent (m) of the particles' position along their widest direction."""
    cov = np.asarray(belief.covariance)[:2, :2]
    return float(np.sqrt(max(np.linalg.eigvalsh(0.5 * (cov + cov.T))[-1], 0.0)))


class ScriptedTeacher:
    """A simulated person with a slider: h from the particle spread, lagged and noisy.

    Parameters
    ----------
    config : TeacherConfig
    rng : numpy.random.Generator
        Slider noise.
    """

    def __init__(self, config: TeacherConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.slider = 0.0

    def wanted(self, spread: float) -> float:
        """The h the teacher aims for at a particle spread (m), in [0, 1]."""
        c = self.config
        return float(np.clip((c.sigma_high - spread) / (c.sigma_high - c.sigma_low), 0.0, 1.0))

    def update(self, dt: float, belief: Belief) -> float:
        """Move the slider for one step of ``dt`` seconds; return the (noisy) h in [0, 1]."""
        target = self.wanted(particle_spread(belief))
        alpha = 1.0 if self.config.lag_s <= 0.0 else min(1.0, dt / self.config.lag_s)
        self.slider += alpha * (target - self.slider)
        noisy = self.slider + self.config.noise_std * self.rng.standard_normal()
        return float(np.clip(noisy, 0.0, 1.0))


class GuiSlider:
    """A real slider in the PyBullet GUI (``addUserDebugParameter``)."""

    def __init__(self, client_id: int) -> None:
        import pybullet as p

        self._p, self._cid = p, client_id
        self._id = p.addUserDebugParameter(
            "h (0 search, 1 grasp)", 0.0, 1.0, 0.0, physicsClientId=client_id
        )

    def update(self, dt: float, belief: Belief) -> float:
        value = self._p.readUserDebugParameter(self._id, physicsClientId=self._cid)
        return float(np.clip(value, 0.0, 1.0))


def settled_samples(
    t: np.ndarray, S: np.ndarray, H: np.ndarray, period: float, lag: float, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """The (s, h) pairs of a teaching run at which the teacher's slider had settled.

    The slider trails what the teacher sees by about ``lag``: while it is still moving
    after a sudden change of s (one contact can localise the cylinder), h does not yet
    say what the teacher wants at that s. A sample is kept when the slider (smoothed over
    ``lag / 2`` against its noise) moved less than ``tol`` over the last ``lag`` seconds.

    Parameters
    ----------
    t : array, shape (T,)
    S : array, shape (T, m)
    H : array, shape (T,)
    period : float
        Time between samples (s).
    lag, tol : float
        Settling window (s) and largest slider change in it.

    Returns
    -------
    S : array, shape (n, m)
    H : array, shape (n,)
    """
    dt = float(np.median(np.diff(t)))
    every = max(1, int(round(period / dt)))
    window = max(1, int(round(0.5 * lag / dt)))
    smooth = np.convolve(H, np.ones(window) / window, mode="full")[: len(H)]
    back = max(1, int(round(lag / dt)))
    moved = np.full(len(H), np.inf)
    moved[back:] = np.abs(smooth[back:] - smooth[:-back])
    keep = np.zeros(len(H), dtype=bool)
    keep[::every] = True
    keep &= moved <= tol
    return S[keep], H[keep]


class TeacherActivation:
    """h_s that returns the teacher's current slider value (whatever s is)."""

    input_dim = 1

    def __init__(self) -> None:
        self.value = 0.0

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        S = np.asarray(s, dtype=float)
        return self.value if S.ndim <= 1 else np.full(S.shape[0], self.value)


class TeachHsTask(SearchGraspTask):
    """The search-and-grasp task driven by a teacher's h; records and fits h_s.

    Parameters
    ----------
    teacher : dict
        :class:`TeacherConfig` keys.
    samples_file : str
        File name (in the run directory) of the recorded samples (``.npz``).
    gp : dict
        Hyper-parameters of the fitted GP activation
        (:func:`~emds_lab.learning.activation_learning.fit_activation_from_samples`).
    Others : see :class:`~emds_lab.experiments.exp1.search_grasp.SearchGraspTask`.

    Notes
    -----
    The samples file and ``fig4_hs.png`` are written into the run directory whatever
    ``plot`` says (``plot`` switches Fig. 7 only).
    """

    def __init__(
        self,
        name: str,
        duration: float,
        teacher: dict | None = None,
        samples_file: str = "teacher_samples.npz",
        gp: dict | None = None,
        **options: Any,
    ) -> None:
        super().__init__(name, duration, **options)
        self.teacher_config = TeacherConfig(**(teacher or {}))
        self.samples_file = samples_file
        self.gp = dict(gp or {})
        self._teacher: Any = None
        self._activation = TeacherActivation()

    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        parts = super().build(cfg, rng)
        world = parts.plant.world
        if world.config.gui:
            self._teacher = GuiSlider(world.client_id)
        else:
            self._teacher = ScriptedTeacher(
                self.teacher_config, np.random.default_rng(rng.integers(2**32))
            )
        parts.ds.activation = self._activation
        return parts

    def on_step(self, step: Step, parts: LoopParts) -> None:
        self._activation.value = self._teacher.update(parts.plant.dt, step.belief)
        super().on_step(step, parts)
        step.extra["particle_spread"] = particle_spread(step.belief)

    def samples(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        """The recorded (s (n, 1), h (n,)) pairs (:func:`settled_samples` of the run)."""
        c = self.teacher_config
        return settled_samples(traj.t, traj.s, traj.h, c.sample_period_s, c.lag_s, c.settle_tol)

    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        S, H = self.samples(traj)
        return super().metrics(traj, parts) | {"n_samples": int(len(H))}

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        out_dir = Path(out_dir)
        paths = super().plots(traj, out_dir, cfg)
        S, H = self.samples(traj)
        paths.append(save_activation_samples(out_dir / self.samples_file, S, H))
        model = fit_activation_from_samples(S, H, **self.gp)
        paths.append(plot_hs(model, (S, H), out_dir / "fig4_hs.png"))
        return paths


def plot_hs(model: Any, samples: tuple[np.ndarray, np.ndarray], path: str | Path) -> Path:
    """The learned h_s(s) with its samples and the GP's +-2 std band (paper Fig. 4)."""
    from matplotlib.figure import Figure  # no pyplot: no global backend or figure state

    from emds_lab.learning.plotting import plot_activation

    fig = Figure(figsize=(5.5, 3.8))
    ax = fig.add_subplot()
    plot_activation(ax, model, samples, s_range=(0.0, max(1.1, float(np.max(samples[0])))),
                    xlabel="s: PF position uncertainty [-]")
    ax.set_ylabel("$h_s$ [-]")
    ax.set_title("Experiment 1: h_s learned from the teacher (cf. Fig. 4)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def merge_samples(
    out: str | Path,
    run_dirs: list[str | Path],
    every: int = 1,
    samples_file: str = "teacher_samples.npz",
) -> Path:
    """Concatenate the teacher samples of several teaching runs into one ``.npz``.

    Parameters
    ----------
    out : Path
        The merged file (e.g. ``emds_lab/data/exp1_teacher_samples.npz``).
    run_dirs : list of paths
        Run directories of ``task=teach_hs_exp1`` (each holds ``samples_file``).
    every : int
        Keep every ``every``-th sample of each run.
    """
    from emds_lab.learning.activation_learning import load_activation_samples

    S, H = [], []
    for run_dir in run_dirs:
        s, h = load_activation_samples(Path(run_dir) / samples_file)
        S.append(s[::every])
        H.append(h[::every])
    if not S:
        raise ValueError("merge_samples: no run directories given")
    return save_activation_samples(out, np.concatenate(S), np.concatenate(H))


def main(argv: list[str] | None = None) -> int:
    """``python -m emds_lab.experiments.exp1.teach_hs OUT.npz RUN_DIR... [--every N]``."""
    from emds_lab.args import ArgumentParser

    parser = ArgumentParser(description=merge_samples.__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("run_dirs", type=Path, nargs="+")
    parser.add_argument("--every", type=int, default=1)
    args = parser.parse_args(argv)
    path = merge_samples(args.out, args.run_dirs, args.every)
    logging.basicConfig(level=logging.INFO)
    log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
