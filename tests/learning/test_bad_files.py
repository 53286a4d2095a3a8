"""Issue 11 (learning loaders and artifacts): every damaged or malformed file gives one
DataError naming the file and the field; artifacts are validated on load."""

import json

import numpy as np
import pytest

from emds_lab.learning import (
    SEDS,
    DataError,
    StableLinearDS,
    load_activation_samples,
    load_demonstrations,
    load_model,
    save_model,
    stack_demonstrations,
)
from emds_lab.learning.synthetic import handwriting_demonstrations

T = np.linspace(0.0, 1.0, 20)
POS = np.column_stack([np.linspace(0, 1, 20), np.linspace(0, 2, 20) ** 2])


def _write(path, data):
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


def _npz(path, **arrays):
    np.savez(path, **arrays)
    return path


def _truncated(path):
    _npz(path, t=T, pos=POS)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _npy_renamed(path):
    np.save(path.with_suffix(".npy"), POS)
    path.with_suffix(".npy").rename(path)
    return path


DEMO_CASES = {
    "zero-byte npz": (lambda p: _write(p / "d.npz", b""), "empty file"),
    "truncated npz": (lambda p: _truncated(p / "d.npz"), "d.npz"),
    "npy renamed npz": (lambda p: _npy_renamed(p / "d.npz"), "single .npy array"),
    "complex positions": (lambda p: _npz(p / "d.npz", t=T, pos=POS + 1j), "'pos' holds complex"),
    "motionless": (lambda p: _npz(p / "d.npz", t=T, pos=np.ones((20, 2))), "'pos' is motionless"),
    "nan positions": (lambda p: _npz(p / "d.npz", t=T, pos=np.where(POS > 3, np.nan, POS)),
                      "'pos' has a non-finite value"),
    "header-only csv": (lambda p: _write(p / "d.csv", "t,x0,x1\n"),
                        "header only"),
    "binary csv": (lambda p: _write(p / "d.csv", b"\xff\xfe\x00\x81" * 10),
                   "not a readable text CSV"),
}


@pytest.mark.parametrize("case", list(DEMO_CASES))
def test_damaged_demonstration_files(case, tmp_path):
    make, match = DEMO_CASES[case]
    path = make(tmp_path)
    with pytest.raises(DataError, match=match) as err:
        load_demonstrations(path)
    assert str(path.name) in str(err.value)


SAMPLE_CASES = {
    "header-only csv": (lambda p: _write(p / "s.csv", "s0,h\n"),
                        "header only"),
    "zero-byte npz": (lambda p: _write(p / "s.npz", b""), "empty file"),
    "npy renamed npz": (lambda p: _npy_renamed(p / "s.npz"), "single .npy array"),
    "nan h": (lambda p: _npz(p / "s.npz", s=T, h=np.where(T > 0.5, np.nan, T)), "'h' has a non"),
    "h outside [0, 1]": (lambda p: _npz(p / "s.npz", s=T, h=2 * T), r"'h' must lie in \[0, 1\]"),
    "short row": (lambda p: _write(p / "s.csv", "s0,h\n0.1,0.5\n0.2\n"),
                  "data row 2 has 1 fields"),
    "missing file": (lambda p: p / "nope.npz", "not found"),
}


@pytest.mark.parametrize("case", list(SAMPLE_CASES))
def test_damaged_activation_sample_files(case, tmp_path):
    make, match = SAMPLE_CASES[case]
    path = make(tmp_path)
    with pytest.raises(DataError, match=match) as err:
        load_activation_samples(path)
    assert str(path.name) in str(err.value)


@pytest.fixture(scope="module")
def fitted():
    demos = handwriting_demonstrations("s_curve", np.random.default_rng(0), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    return {"seds": SEDS(n_components=2, max_iter=30).fit(X, V, g),
            "stable_linear_ds": StableLinearDS().fit(X, V, g)}


def _edit_json(path, edit):
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))


def _edit_array(path, name, edit):
    npz = path.with_suffix(".npz")
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    arrays[name] = edit(arrays[name])
    np.savez(npz, **arrays)


ARTIFACT_CASES = {
    "spec without shape": ("seds", lambda p: _edit_json(
        p, lambda d: d["arrays"]["A"].pop("shape")), "arrays.A must be"),
    "not json": ("seds", lambda p: p.write_text("{not json"), "not valid JSON"),
    "nan array": ("seds", lambda p: _edit_array(p, "means", lambda a: a * np.nan),
                  "'means' .*NaN"),
    "negative priors": ("seds", lambda p: _edit_array(p, "priors", lambda a: -a),
                        "'priors'.*positive"),
    "sign-flipped SEDS A": ("seds", lambda p: _edit_array(p, "A", lambda a: -a),
                            "'A' is not stable"),
    "sign-flipped linear A": ("stable_linear_ds", lambda p: _edit_array(p, "A", lambda a: -a),
                              "'A' is not stable"),
    "truncated npz": ("seds", lambda p: p.with_suffix(".npz").write_bytes(
        p.with_suffix(".npz").read_bytes()[:100]), "od.npz"),
    "negative margin": ("seds", lambda p: _edit_json(
        p, lambda d: d["params"].update(margin=-1.0)), "'margin'.*> 0"),
    "wrong shape": ("stable_linear_ds", lambda p: _edit_array(p, "attractor", lambda a: a[:1]),
                    "has shape"),
    "params not numbers": ("seds", lambda p: _edit_json(
        p, lambda d: d["params"].update(max_iter="many")), "'max_iter'.*finite number"),
}


@pytest.mark.parametrize("case", list(ARTIFACT_CASES))
def test_artifacts_are_validated_on_load(case, fitted, tmp_path):
    kind, damage, match = ARTIFACT_CASES[case]
    path = save_model(tmp_path / "od", fitted[kind])
    load_model(path)  # intact: loads
    damage(path)
    with pytest.raises(DataError, match=match) as err:
        load_model(path)
    assert "od.json" in str(err.value) or "od.npz" in str(err.value)  # names the file
