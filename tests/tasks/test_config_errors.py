"""Bad configs fail with the key named, on the command line and in YAML files."""

import pytest
from hydra import compose, initialize_config_dir

from emds_lab.paths import CONF_DIR
from emds_lab.tasks.runner import run_task
from emds_lab.tasks.schemas import ConfigError


@pytest.mark.parametrize("override,key", [
    ("od.max_sped=1.0", "od.max_sped"),
    ("od.max_speed=fast", "od.max_speed"),
    ("task.duraton=2", "task.duraton"),
    ("modulation.locality.radius=wide", "modulation.locality.radius"),
])
def test_cli_rejects_misspelt_keys_and_wrong_types(cli, tmp_path, override, key):
    proc = cli("emds_lab.cli.main", override, f"hydra.run.dir={tmp_path}")
    assert proc.returncode != 0
    assert key in proc.stderr


def test_user_yaml_without_schema_is_validated_by_target(cli, tmp_path):
    (tmp_path / "od").mkdir()
    (tmp_path / "od" / "mine.yaml").write_text(
        "_target_: emds_lab.tasks.components.linear_od\nA: 3.0\nattractor: [0, 0]\nmax_sped: 2\n")
    proc = cli("emds_lab.cli.main", "--config-dir", str(tmp_path), "od=mine",
               f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2
    assert "od.max_sped" in proc.stderr and "max_speed" in proc.stderr


def test_builder_errors_name_the_component():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=fig1a", "modulation.kappa_min=-1.5"])
    with pytest.raises(ConfigError, match="modulation.*kappa_min"):
        run_task(cfg, run_dir=None)
