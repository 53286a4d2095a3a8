"""The emds sweeper (the default ``hydra/sweeper``): the same jobs as Hydra's basic sweeper,
the same config for every job from a composed template, a cheap up-front check."""

import json

import pytest
from hydra import initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper  # the reference only
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import RunMode
from omegaconf import OmegaConf

from emds_lab.cli.main import CONF_DIR
from emds_lab.sweep.compose import TemplateConfigLoader, clear_templates
from emds_lab.sweep.expand import representative_jobs, sweep_jobs, sweep_values
from tests.conftest import REPO, run_cli

EXP1 = ["object=cylinder,cross,drill", "condition=emds,lmds", "seed=range(50)"]


@pytest.mark.parametrize("overrides", [
    EXP1,
    ["task=fig1a", "od.A=5,10,-1", "signal.t1=0.3,0.9"],
    ["seed=0", "task=fig1a,fig1b", "seed=1,2"],  # a repeated key keeps its place
    ["seed=range(3)", "+foo=1,2", "~bar"],
    ["x=choice(a,b)", "y=sort(3,1,2)", "z=1"],
    [],
])
def test_jobs_are_those_of_hydras_basic_sweeper(overrides):
    parsed = OverridesParser.create().parse_overrides(overrides)
    expected = BasicSweeper.split_arguments(parsed, None)[0]
    assert sweep_jobs(overrides) == expected


def test_representative_jobs_use_every_value_with_few_configs():
    values = sweep_values(EXP1)
    jobs = sweep_jobs(EXP1)
    picked = [jobs[i] for i in representative_jobs(values)]
    assert len(jobs) == 300 and len(picked) <= 6
    for key in ("object", "condition"):
        for value in values[key]:
            assert any(value in job for job in picked), value
    assert any("seed=0" in job for job in picked) and any("seed=49" in job for job in picked)


def test_a_number_of_another_kind_among_numbers_is_checked():
    values = sweep_values(["seed=0,1,1.5,2,3", "od.A=5,10"])
    jobs = sweep_jobs(["seed=0,1,1.5,2,3", "od.A=5,10"])
    picked = [jobs[i] for i in representative_jobs(values)]
    assert any("seed=1.5" in job for job in picked)
    assert not any("seed=1" in job or "seed=2" in job for job in picked)


def test_the_sweep_machinery_uses_no_private_hydra_api():
    for folder in (REPO / "emds_lab" / "sweep", REPO / "hydra_plugins" / "emds_lab_plugins"):
        for path in folder.glob("*.py"):
            assert "hydra._internal" not in path.read_text(), path


@pytest.mark.slow
def test_every_job_config_equals_hydras_composition():
    sweep = ["object=cylinder,cross", "condition=emds,lmds", "seed=range(3)",
             "task.duration=2.5,3", "log.enabled=false"]
    clear_templates()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        master = loader.load_configuration("config", ["experiment=exp1", *sweep],
                                           run_mode=RunMode.MULTIRUN)
        templates = TemplateConfigLoader(loader)
        for job in sweep_jobs(sweep):
            fast = templates.load_sweep_config(master, job)
            full = loader.load_sweep_config(master, job)
            assert OmegaConf.to_yaml(fast) == OmegaConf.to_yaml(full), job
            assert fast.hydra.overrides.task == job
        assert templates.stats == {"composed": 4, "from_template": 20}
        with pytest.raises(Exception, match="seed"):  # a bad value: Hydra's own error
            templates.load_sweep_config(master, ["object=cross", "condition=emds", "seed=abc",
                                                 "task.duration=3", "log.enabled=false"])


def test_a_bad_value_late_in_a_sweep_stops_it_before_any_trial(tmp_path):
    sweep_dir = tmp_path / "sweep"
    proc = run_cli("emds_lab.cli", "-m", "task=fig1a", "task.duration=0.05,0.1,oops",
                   "seed=0,1", f"hydra.sweep.dir={sweep_dir}")
    assert proc.returncode != 0
    assert "oops" in proc.stderr and "task.duration" in proc.stderr
    assert not list(sweep_dir.glob("*/.trial.json"))  # nothing ran


def test_default_sweeper_is_emds_and_runs_the_jobs(tmp_path):
    sweep_dir = tmp_path / "sweep"
    proc = run_cli("emds_lab.cli", "-m", "task=fig1a", "task.duration=0.05",
                   "task.plot=false", "seed=0,1,2", "hydra.launcher.n_jobs=2",
                   f"hydra.sweep.dir={sweep_dir}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    multirun = OmegaConf.load(sweep_dir / "multirun.yaml")
    assert multirun.hydra.sweeper._target_.endswith("EMDSSweeper")
    runs = sorted(p for p in sweep_dir.iterdir() if p.is_dir())
    assert [OmegaConf.load(r / ".hydra" / "config.yaml").seed for r in runs] == [0, 1, 2]
    for run in runs:
        hydra_cfg = OmegaConf.load(run / ".hydra" / "hydra.yaml").hydra
        assert run.name == f"{hydra_cfg.job.num}_{hydra_cfg.job.override_dirname}"
        assert json.loads((run / ".trial.json").read_text())["status"] == "completed"


def test_loky_workers_check_memory_with_psutil_instead_of_collecting_after_each_job():
    # without psutil, loky runs a full gc.collect() after every job (94 ms per Exp.-1
    # trial here); psutil is a dependency so that it does not (README, Dependencies)
    from joblib.externals.loky import process_executor

    assert process_executor._USE_PSUTIL


def test_a_worker_freezes_its_long_lived_objects_once():
    import gc

    from hydra_plugins.emds_lab_plugins import emds_launcher as launcher

    gc.unfreeze()  # whatever an earlier in-process sweep froze
    launcher._WORKER["frozen"] = False
    try:
        launcher._freeze_long_lived()
        frozen = gc.get_freeze_count()
        assert frozen > 0 and launcher._WORKER["frozen"]
        launcher._freeze_long_lived()  # once per worker: nothing more is frozen
        assert gc.get_freeze_count() == frozen
    finally:
        gc.unfreeze()
        launcher._WORKER["frozen"] = False
