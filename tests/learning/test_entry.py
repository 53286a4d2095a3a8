import json

import numpy as np
import pytest

from emds_lab.ds import (
    EMDS,
    BumpLocality,
    LinearDS,
    Modulation,
    ProgrammedMap,
    SmoothStepActivation,
)
from emds_lab.learning import (
    GPMDS,
    SEDS,
    GPMDSLearnConfig,
    fit_activation_from_samples,
    fit_gpmds_from_config,
    fit_hs_from_config,
    fit_od,
    fit_od_from_config,
    load_activation,
    load_gpmds_modulation,
    load_model,
    load_od,
    make_demonstrations,
    save_activation_samples,
    save_demonstrations,
    save_model,
)

from .helpers import HOLDOUT


@pytest.fixture(scope="module")
def demos_file(tmp_path_factory, curved_demos):
    return save_demonstrations(tmp_path_factory.mktemp("demos") / "curved.npz", curved_demos)


def test_learn_od_seds_writes_artifact_and_plot(demos_file, tmp_path):
    res = fit_od_from_config({"demos": str(demos_file), "method": "seds", "n_components": 3,
                              "max_iter": 200, "holdout": HOLDOUT}, out_dir=tmp_path)
    assert isinstance(res.model, SEDS)
    assert res.artifact == tmp_path / "od.json" and res.figure == tmp_path / "od.png"
    assert res.figure.stat().st_size > 10_000
    r = res.report
    json.dumps(r)  # flat JSON-able
    assert r["n_train_demos"] == 8 and r["n_test_demos"] == 4
    assert r["test_velocity_error"] < 0.05 and r["test_dtw_max"] < 0.01
    assert r["test_final_distance_max"] < 0.03
    back = load_model(res.artifact)
    X = np.random.default_rng(0).normal(size=(20, 2))
    assert np.array_equal(back.predict(X), res.model.predict(X))


def test_learn_od_linear_then_gpmds_from_its_artifact(demos_file, tmp_path):
    od = fit_od_from_config({"demos": str(demos_file), "method": "linear", "artifact": "lin",
                             "plot": False}, out_dir=tmp_path)
    assert od.figure is None and od.report["train_velocity_error"] > 0.3  # a line is not enough
    cfg = GPMDSLearnConfig(demos=str(demos_file), od_artifact=str(od.artifact),
                           length_scale=0.3, speed_threshold=0.1, angle_threshold=0.1)
    res = fit_gpmds_from_config(cfg, out_dir=tmp_path)
    assert isinstance(res.model, GPMDS) and (tmp_path / "gp_mds.png").is_file()
    assert res.report["train_velocity_error"] < res.report["od_train_velocity_error"] / 4
    assert res.report["n_support"] == res.model.n_support_


def test_learn_hs_from_samples_and_from_velocities(tmp_path):
    rng = np.random.default_rng(0)
    S = rng.uniform(0, 5, 60)
    save_activation_samples(tmp_path / "samples.csv", S, np.clip(1 - (S - 2) / 2, 0, 1))
    res = fit_hs_from_config({"source": "samples", "samples": str(tmp_path / "samples.csv"),
                              "length_scale": [0.8]}, out_dir=tmp_path)
    assert res.report["n_samples"] == 60 and res.report["train_rmse"] < 0.05
    assert (tmp_path / "hs.png").is_file()
    # Velocities: demonstrations that record s, and the EMDS from a GP-MDS artifact.
    od = LinearDS(np.eye(2), np.zeros(2))
    pm = ProgrammedMap(2, np.deg2rad(80), BumpLocality(np.zeros(2), 1.5), speed_factor=2.0)
    truth = EMDS(od, Modulation(pm), SmoothStepActivation(1.0, 3.0))
    ang = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    demos = make_demonstrations(truth.velocity, np.column_stack([np.cos(ang), np.sin(ang)]), 0.05,
                                80, signal=lambda t: np.array([t]))
    save_demonstrations(tmp_path / "with_s.csv", demos)
    # GP-MDS learned from h = 1 demonstrations of the same modulation.
    full = make_demonstrations(lambda x: truth.velocity_at_h(x, 1.0),
                               np.column_stack([np.cos(ang + 0.2), np.sin(ang + 0.2)]), 0.05, 80)
    X = np.concatenate([d.pos for d in full])
    V = np.concatenate([d.vel for d in full])
    g = np.repeat(np.arange(6), 81)
    gp = GPMDS(od, length_scale=0.4, speed_threshold=0.05, angle_threshold=0.05).fit(X, V, g)
    save_model(tmp_path / "gp", gp)
    res = fit_hs_from_config({"source": "velocities", "demos": str(tmp_path / "with_s.csv"),
                              "gpmds_artifact": str(tmp_path / "gp.json"), "length_scale": [0.5],
                              "noise_std": 0.05, "artifact": "hs_vel"}, out_dir=tmp_path)
    assert res.report["n_estimated"] > 200
    q = np.linspace(0.5, 3.5, 31)[:, None]
    err = np.abs(res.model(q) - SmoothStepActivation(1.0, 3.0)(q))
    assert err.max() < 0.15, err.max()


def test_config_errors_name_the_key(demos_file):
    with pytest.raises(ValueError, match=r"unknown keys \['n_component'\]"):
        fit_od_from_config({"demos": str(demos_file), "n_component": 3})
    with pytest.raises(ValueError, match="required key 'demos'"):
        fit_od_from_config({"method": "linear"})
    with pytest.raises(ValueError, match="method must be 'linear' or 'seds', got 'gmr'"):
        fit_od_from_config({"demos": str(demos_file), "method": "gmr"})
    with pytest.raises(ValueError, match=r"holdout: indices \[40\] out of range"):
        fit_od_from_config({"demos": str(demos_file), "holdout": [40]})
    with pytest.raises(ValueError, match="od_artifact"):
        fit_gpmds_from_config({"demos": str(demos_file)})
    with pytest.raises(ValueError, match="needs the key 'samples'"):
        fit_hs_from_config({"source": "samples"})
    with pytest.raises(ValueError, match="record no signal 's'"):
        fit_hs_from_config({"source": "velocities", "demos": str(demos_file)},
                           emds=EMDS(LinearDS(np.eye(2), np.zeros(2))))


def test_factories_for_task_configs(demos_file, tmp_path):
    od = fit_od(demos=str(demos_file), method="linear")
    assert od.dim == 2 and callable(od)
    path = save_model(tmp_path / "od", od)
    assert np.array_equal(load_od(path).A_, od.A_)
    X = np.random.default_rng(0).uniform(-1, 1, (50, 2))
    gp = GPMDS(od).fit(X, -2 * X)
    mod = load_gpmds_modulation(save_model(tmp_path / "gp", gp), identity_radius=0.1)
    assert mod.identity_radius == 0.1 and mod.kappa_max == gp.kappa_max
    with pytest.raises(ValueError, match="not original dynamics"):
        load_od(tmp_path / "gp.json")
    hs = fit_activation_from_samples(np.linspace(0, 1, 10), np.linspace(1, 0, 10))
    back = load_activation(save_model(tmp_path / "hs", hs))
    assert np.array_equal(back(np.linspace(0, 1, 7)[:, None]), hs(np.linspace(0, 1, 7)[:, None]))
