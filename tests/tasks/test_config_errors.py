"""Bad configs fail with the key named, on the command line and in YAML files."""

import pytest
from hydra import compose, initialize_config_dir

from emds_lab.paths import CONF_DIR
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.runner import run_task


@pytest.mark.parametrize("override,key", [
    ("od.max_sped=1.0", "od.max_sped"),
    ("od.max_speed=fast", "od.max_speed"),
    ("task.duraton=2", "task.duraton"),
    ("modulation.locality.radius=wide", "modulation.locality.radius"),
])
def test_cli_rejects_misspelt_keys_and_wrong_types(cli, tmp_path, override, key):
    proc = cli("emds_lab.cli", override, f"hydra.run.dir={tmp_path}")
    assert proc.returncode != 0
    assert key in proc.stderr


@pytest.mark.parametrize("override,key", [
    ("estimator.reseed_ess=abc", "estimator.reseed_ess"),
    ("estimator.n_particles=1.5", "estimator.n_particles"),
    ("estimator.ess_threshold=[0.5]", "estimator.ess_threshold"),
])
def test_cli_rejects_wrong_types_of_filter_keys(cli, tmp_path, override, key):
    """The filter's schema is derived from ParticleFilterConfig's type hints: a value of the
    wrong type is a config error naming the key (it used to reach the dataclass as a string
    and fail there with a TypeError traceback)."""
    proc = cli("emds_lab.cli", "task=search_grasp", override, f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert key in proc.stderr and "Traceback" not in proc.stderr


def test_filter_schema_is_typed():
    import dataclasses

    import emds_lab.experiments  # noqa: F401  (registers the schemas)
    from emds_lab.experiments.exp1.schemas import ParticleFilterConf

    types = {f.name: f.type for f in dataclasses.fields(ParticleFilterConf)}
    assert types["n_particles"] is int and types["reseed_ess"] is float
    assert types["resampler"] is str


def test_user_yaml_without_schema_is_validated_by_target(cli, tmp_path):
    (tmp_path / "od").mkdir()
    (tmp_path / "od" / "mine.yaml").write_text(
        "_target_: emds_lab.tasks.components.linear_od\nA: 3.0\nattractor: [0, 0]\nmax_sped: 2\n")
    proc = cli("emds_lab.cli", "--config-dir", str(tmp_path), "od=mine",
               f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2
    assert "od.max_sped" in proc.stderr and "max_speed" in proc.stderr


def test_builder_errors_name_the_component():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=fig1a", "modulation.kappa_min=-1.5"])
    with pytest.raises(ConfigError, match="modulation.*kappa_min"):
        run_task(cfg, run_dir=None)
