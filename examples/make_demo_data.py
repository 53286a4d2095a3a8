"""Regenerate the small demonstration files shipped in emds_lab/data/.

    python examples/make_demo_data.py

demos_curved_2d.npz : 10 demonstrations of a curved 2-D DS (emds_lab.learning.CurvedDS)
                      towards the origin, 1 mm position noise, 0.02 s sampling, no
                      velocities (they are estimated on load).
hs_samples_1d.npz   : 120 teacher samples (s, h) of a falling smooth step (h = 1 below
                      s = 0.2, 0 above s = 0.6) with slider noise of std 0.05.
"""

from pathlib import Path

import numpy as np

from emds_lab.ds import SmoothStepActivation
from emds_lab.learning import CurvedDS, make_demonstrations, save_activation_samples
from emds_lab.learning.demonstrations import save_demonstrations

DATA = Path(__file__).resolve().parents[1] / "emds_lab" / "data"


def main() -> None:
    rng = np.random.default_rng(2017)
    angles = np.linspace(0.3, 2 * np.pi - 0.3, 10)
    starts = np.c_[np.cos(angles), np.sin(angles)] * 1.0
    demos = make_demonstrations(CurvedDS(np.zeros(2)), starts, dt=0.02, n_steps=150,
                                noise_std=1e-3, rng=rng)
    demos = [type(d).from_arrays(d.t, d.pos, source="curved_2d") for d in demos]
    save_demonstrations(DATA / "demos_curved_2d.npz", demos)
    s = rng.uniform(0.0, 1.0, 120)
    h = np.clip(SmoothStepActivation(0.2, 0.6, 1.0, 0.0)(s) + rng.normal(0, 0.05, 120), 0, 1)
    save_activation_samples(DATA / "hs_samples_1d.npz", s[:, None], h)


if __name__ == "__main__":
    main()
