"""emds_lab.numerics: the same floating-point code paths on every x86-64 CPU with AVX2."""

import json
import os
import subprocess
import sys

import pytest

from emds_lab import numerics

AVX2 = {"avx2", "fma"} <= numerics._cpu_flags()


@pytest.fixture
def clean_env(monkeypatch):
    for key in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", numerics.OPT_OUT):
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setattr(numerics.platform, "machine", lambda: "x86_64")
    return monkeypatch


def test_pin_sets_both_variables_on_an_avx2_cpu(clean_env):
    clean_env.setattr(numerics, "_cpu_flags", lambda: {"sse2", "avx", "avx2", "fma"})
    done = numerics.pin()
    assert done == {"OPENBLAS_CORETYPE": "Haswell",
                    "NPY_DISABLE_CPU_FEATURES": numerics._numpy_names()}
    assert os.environ["OPENBLAS_CORETYPE"] == "Haswell"
    assert "AVX512_ICL" in os.environ["NPY_DISABLE_CPU_FEATURES"]


def test_pin_keeps_what_the_user_set_and_can_be_turned_off(clean_env):
    clean_env.setattr(numerics, "_cpu_flags", lambda: {"avx2", "fma"})
    clean_env.setenv("OPENBLAS_CORETYPE", "SkylakeX")
    assert set(numerics.pin()) == {"NPY_DISABLE_CPU_FEATURES"}
    assert os.environ["OPENBLAS_CORETYPE"] == "SkylakeX"
    clean_env.delenv("NPY_DISABLE_CPU_FEATURES")
    clean_env.setenv(numerics.OPT_OUT, "1")
    assert numerics.pin() == {} and "NPY_DISABLE_CPU_FEATURES" not in os.environ


def test_pin_leaves_cpus_it_cannot_pin_alone(clean_env):
    # without AVX2 the Haswell kernels would not run; on other architectures nothing applies
    clean_env.setattr(numerics, "_cpu_flags", lambda: {"sse2", "sse4_2"})
    assert numerics.pin() == {}
    clean_env.setattr(numerics, "_cpu_flags", lambda: {"avx2", "fma"})
    clean_env.setattr(numerics.platform, "machine", lambda: "aarch64")
    assert numerics.pin() == {} and "OPENBLAS_CORETYPE" not in os.environ


def test_numpy_target_names_follow_the_numpy_version(monkeypatch):
    monkeypatch.setattr(numerics.metadata, "version", lambda name: "2.4.6")
    assert numerics._numpy_names() == "X86_V4 AVX512_ICL AVX512_SPR"
    monkeypatch.setattr(numerics.metadata, "version", lambda name: "1.26.4")
    assert "AVX512_SKX" in numerics._numpy_names()


@pytest.mark.skipif(not AVX2, reason="the pin applies to x86-64 CPUs with AVX2 and FMA only")
def test_pin_before_numpy_pins_this_process():
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", numerics.OPT_OUT)}
    code = ("from emds_lab.numerics import pin; pin(); import numpy, scipy.linalg, json; "
            "from emds_lab.numerics import report; print(json.dumps(report()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True).stdout
    got = json.loads(out)
    assert got["pinned"] and got["openblas_core"] == ["Haswell"]
    assert not any("512" in name or name == "X86_V4" for name in got["numpy_simd"])
    assert got["numpy_loaded_before_pin"] is False


@pytest.mark.skipif(not AVX2, reason="the pin applies to x86-64 CPUs with AVX2 and FMA only")
@pytest.mark.parametrize("sweep", [False, True], ids=["run", "sweep_workers"])
def test_the_command_line_entry_point_pins_its_runs(tmp_path, sweep):
    """``emds-lab`` (here ``python -m emds_lab.cli``, the same entry) pins before numpy
    loads, from an environment without the variables, and a sweep's workers inherit the
    pin; every run's log records it."""
    from emds_lab.log import read_run

    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", numerics.OPT_OUT)}
    where = (["-m", "seed=1,2", f"hydra.sweep.dir={tmp_path}", "hydra.launcher.n_jobs=2"]
             if sweep else [f"hydra.run.dir={tmp_path}"])
    proc = subprocess.run([sys.executable, "-m", "emds_lab.cli", *where, "task=fig1a",
                           "task.plot=false"], capture_output=True, text=True,
                          env={**env, "MPLBACKEND": "Agg"}, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    logs = sorted(tmp_path.glob("**/run.mcap"))
    assert len(logs) == (2 if sweep else 1)
    for log in logs:
        got = json.loads(read_run(log).metadata["run"]["numerics"])
        assert got["pinned"] and got["openblas_core"] == ["Haswell"]
        assert not any("512" in name or name == "X86_V4" for name in got["numpy_simd"])


TRIAL = """
import hashlib, emds_lab
import numpy as np
from emds_lab.bench.trial import compose_trial
from emds_lab.tasks.runner import run_task
cfg = compose_trial(["object=drill", "seed=3", "condition=emds", "task.duration=5.0",
                     "estimator.measurement=field"], log=False)
r = run_task(cfg, None)
t = r.trajectory
print(hashlib.sha256(t.x.tobytes() + t.h.tobytes() + t.xdot_des.tobytes()).hexdigest(),
      r.metrics["n_contacts"], r.metrics["n_filter_updates"])
"""


@pytest.mark.slow
@pytest.mark.skipif(not AVX2, reason="compares numba's code for this AVX2 CPU with generic x86-64")
def test_the_field_kernel_gives_the_same_trial_compiled_for_any_x86_target(tmp_path):
    """numba is not pinned (emds_lab.numerics): its code for the host CPU and for generic
    x86-64 must give the same trial bit for bit (contacts and filter updates included)."""
    out = {}
    for target in ("host", "generic"):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / target)}
        if target == "generic":
            env["NUMBA_CPU_NAME"] = "generic"
        proc = subprocess.run([sys.executable, "-c", TRIAL], capture_output=True, text=True,
                              env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[target] = proc.stdout.split()
    digest, contacts, updates = out["host"]
    assert int(contacts) > 0 and int(updates) > 5
    assert out["generic"] == out["host"]
