import json

import numpy as np
import pytest

from emds_lab.learning import ArtifactError, load_artifact, save_artifact
from emds_lab.learning.artifacts import artifact_paths, nest_state, unnest_state


def test_round_trip_is_bit_exact_and_keeps_params(tmp_path):
    rng = np.random.default_rng(1)
    arrays = {"a": rng.normal(size=(7, 3)), "i": np.arange(5, dtype=np.int32),
              "empty": np.empty((0, 2))}
    params = {"x": 0.1 + 0.2, "n": 3, "name": "k", "nested": {"l": [1.5, None, True]}}
    path = save_artifact(tmp_path / "model", "thing", params, arrays)
    assert path == tmp_path / "model.json" and (tmp_path / "model.npz").is_file()
    kind, p, a = load_artifact(tmp_path / "model")
    assert kind == "thing" and p == params
    assert set(a) == set(arrays)
    for k in arrays:
        assert a[k].dtype == arrays[k].dtype and a[k].tobytes() == arrays[k].tobytes()
    # Either file of the pair, or the directory, names the same artifact.
    assert load_artifact(tmp_path / "model.npz")[0] == "thing"
    assert load_artifact(tmp_path)[0] == "thing"


def test_directory_uses_kind_as_file_name(tmp_path):
    save_artifact(tmp_path, "seds", {}, {"a": np.ones(2)})
    assert (tmp_path / "seds.json").is_file()
    assert artifact_paths(tmp_path, "seds")[1] == tmp_path / "seds.npz"


def test_errors_name_the_problem(tmp_path):
    with pytest.raises(ArtifactError, match="not found"):
        load_artifact(tmp_path / "nope")
    save_artifact(tmp_path / "m", "seds", {}, {"a": np.ones(2), "b": np.zeros(3)})
    with pytest.raises(ArtifactError, match="holds a 'seds' model, expected 'gp_mds'"):
        load_artifact(tmp_path / "m", kind="gp_mds")
    # Remove one array from the npz: the loader names it.
    np.savez(tmp_path / "m.npz", a=np.ones(2))
    with pytest.raises(ArtifactError, match="array 'b' listed in .* is missing"):
        load_artifact(tmp_path / "m")
    # Wrong shape is detected too.
    np.savez(tmp_path / "m.npz", a=np.ones(3), b=np.zeros(3))
    with pytest.raises(ArtifactError, match="array 'a' .* expected shape"):
        load_artifact(tmp_path / "m")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ArtifactError, match="not valid JSON"):
        load_artifact(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text(json.dumps({"hello": 1}))
    with pytest.raises(ArtifactError, match="not an emds_lab artifact"):
        load_artifact(tmp_path / "other.json")


def test_rejects_non_json_params_and_object_arrays(tmp_path):
    with pytest.raises(ArtifactError, match="params.w has type ndarray"):
        save_artifact(tmp_path / "m", "k", {"w": np.ones(2)}, {})
    with pytest.raises(ArtifactError, match="non-finite"):
        save_artifact(tmp_path / "m", "k", {"w": float("nan")}, {})
    with pytest.raises(ArtifactError, match="dtype object"):
        save_artifact(tmp_path / "m", "k", {}, {"o": np.array([{}, 1], dtype=object)})


def test_pickled_npz_is_refused(tmp_path):
    save_artifact(tmp_path / "m", "k", {}, {"a": np.ones(2)})
    doc = json.loads((tmp_path / "m.json").read_text())
    doc["arrays"]["o"] = {"shape": [2], "dtype": "|O"}
    (tmp_path / "m.json").write_text(json.dumps(doc))
    np.savez(tmp_path / "m.npz", a=np.ones(2), o=np.array([{}, 1], dtype=object))
    with pytest.raises(ValueError, match="pickle"):
        load_artifact(tmp_path / "m")


def test_nesting_round_trip():
    params, arrays = {"own": 1}, {"x": np.ones(1)}
    nest_state("od", ("linear_ds", {"max_speed": None}, {"A": np.eye(2)}), params, arrays)
    assert set(arrays) == {"x", "od.A"}
    kind, p, a = unnest_state("od", params, arrays)
    assert kind == "linear_ds" and p == {"max_speed": None} and set(a) == {"A"}
    with pytest.raises(ArtifactError, match="nested model 'gp'"):
        unnest_state("gp", params, arrays)
