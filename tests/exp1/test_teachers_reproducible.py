"""The shipped teacher / demonstration samples are regenerated from their recorded runs."""

import numpy as np
import pytest

from emds_lab.experiments.teachers import DATA, RECIPES, Recipe, run_recipe, write_npz


def test_write_npz_is_byte_deterministic(tmp_path):
    arrays = {"s": np.arange(6.0).reshape(3, 2), "h": np.array([0.0, 0.5, 1.0]),
              "command": np.asarray("x")}
    a, b = write_npz(tmp_path / "a.npz", arrays), write_npz(tmp_path / "b.npz", arrays)
    assert a.read_bytes() == b.read_bytes()
    with np.load(a, allow_pickle=False) as data:
        assert np.array_equal(data["s"], arrays["s"]) and str(data["command"]) == "x"


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_shipped_file_records_its_runs(name):
    file_name, recipe = RECIPES[name]
    with np.load(DATA / file_name, allow_pickle=False) as data:
        assert list(data["seeds"]) == list(recipe.seeds)
        assert list(data["offsets"]) == list(recipe.offsets)
        assert str(data["command"]) == f"python -m emds_lab.experiments.teachers {name}"
        assert data["h"].size > 100


def test_first_exp1_teaching_run_regenerates_the_head_of_the_shipped_file(tmp_path,
                                                                          monkeypatch):
    file_name, recipe = RECIPES["exp1"]
    one = Recipe(recipe.task, recipe.seeds[:1], recipe.samples_file, every=recipe.every,
                 overrides=recipe.overrides)
    monkeypatch.setitem(RECIPES, "exp1", (file_name, one))
    path = run_recipe("exp1", tmp_path, tmp_path / file_name)
    with np.load(path) as new, np.load(DATA / file_name) as shipped:
        n = new["h"].size
        assert n > 20
        # bit for bit: the first run's samples are the shipped file's first rows
        assert new["h"].tobytes() == shipped["h"][:n].tobytes()
        assert new["s"].tobytes() == shipped["s"][:n].tobytes()
