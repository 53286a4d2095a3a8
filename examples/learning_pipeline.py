"""The paper's learning procedure (section III-E) end to end on synthetic data.

1. SEDS original dynamics from demonstrations of a curved field;
2. GP-MDS reshaping learned on top of it from demonstrations of a modulated field;
3. h_s(s) learned from demonstrated velocities (eq. 6) recorded with a signal s(t).

Writes plots and artifacts to ``out/learning_pipeline/``. Run:
``MPLBACKEND=Agg python examples/learning_pipeline.py``
"""

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from emds_lab.ds import EMDS, BumpLocality, Modulation, ProgrammedMap, SmoothStepActivation
from emds_lab.learning import (
    GPMDS,
    SEDS,
    CurvedDS,
    fit_activation_from_velocities,
    make_demonstrations,
    plot_activation,
    plot_learned_field,
    relative_velocity_error,
    save_model,
    stack_demonstrations,
)


def main(out: Path = Path("out/learning_pipeline")) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    starts = np.column_stack([np.cos(ang), np.sin(ang)])

    # 1. Original dynamics.
    truth_od = CurvedDS(np.zeros(2), curl=1.0)
    demos = make_demonstrations(truth_od, starts, 0.04, 100, noise_std=0.002, rng=rng)
    X, Xdot, groups = stack_demonstrations(demos)
    od = SEDS(n_components=3, random_state=0).fit(X, Xdot, groups)
    print(f"SEDS velocity error {relative_velocity_error(od.predict, X, Xdot):.3f}")
    save_model(out / "od", od)

    # 2. Reshaping: the demonstrations now spiral in a region around (0.4, 0.4).
    bump = ProgrammedMap(2, np.deg2rad(70), BumpLocality(np.array([0.4, 0.4]), 0.6), 1.5)
    truth = EMDS(od, Modulation(bump), SmoothStepActivation(1.0, 3.0))
    mod_demos = make_demonstrations(lambda x: truth.velocity_at_h(x, 1.0), starts, 0.04, 100)
    Xm, Xdm, gm = stack_demonstrations(mod_demos)
    gp = GPMDS(od, speed_threshold=0.1, angle_threshold=0.1).fit(Xm, Xdm, gm)  # GP: "auto"
    print(f"GP-MDS: {gp.n_support_} support points, velocity error "
          f"{relative_velocity_error(od, Xm, Xdm):.3f} (OD) -> "
          f"{relative_velocity_error(gp.predict, Xm, Xdm):.3f}")
    save_model(out / "gp_mds", gp)

    # 3. h_s from velocities demonstrated while s(t) = t runs.
    sig_demos = make_demonstrations(truth.velocity, starts, 0.04, 100,
                                    signal=lambda t: np.array([t]))
    Xs, Xds, _ = stack_demonstrations(sig_demos)
    S = np.concatenate([d.s for d in sig_demos])
    # Where the learned map is weak, its errors exceed what h can explain: ask for a
    # sensitivity of at least 0.3 |f| (with 0.1, h there was off by up to 1).
    hs, est = fit_activation_from_velocities(gp.as_emds(), Xs, Xds, S, length_scale=0.5,
                                             estimate_kwargs={"min_sensitivity": 0.3})
    print(f"eq. 6: {est.counts()}")
    save_model(out / "hs", hs)

    fig = Figure(figsize=(15, 4.5))
    axes = fig.subplots(1, 3)
    plot_learned_field(axes[0], od, demos, title="SEDS original dynamics")
    plot_learned_field(axes[1], gp, mod_demos, title="GP-MDS reshaping")
    plot_activation(axes[2], hs, (S[est.valid], est.h[est.valid]), xlabel="s = t")
    fig.savefig(out / "learning_pipeline.png", dpi=110, bbox_inches="tight")
    print(f"wrote {out}/learning_pipeline.png")


if __name__ == "__main__":
    main()
