import numpy as np
import pytest

from emds_lab.learning import (
    Demonstration,
    DemonstrationError,
    estimate_velocities,
    load_demonstrations,
    save_demonstrations,
    stack_demonstrations,
)


def _demo(T=30, d=2, s=False, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)
    pos = np.column_stack([np.sin(t + k) for k in range(d)]) + 0.0 * rng.normal(size=(T, d))
    return Demonstration.from_arrays(t, pos, np.cos(pos), t[:, None] if s else None)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_save_load_round_trip_several_demos(tmp_path, suffix):
    demos = [_demo(30, 3, s=True, seed=0), _demo(45, 3, s=True, seed=1)]
    path = save_demonstrations(tmp_path / f"d{suffix}", demos)
    back = load_demonstrations(path)
    assert len(back) == 2
    for a, b in zip(demos, back):
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.pos, b.pos)  # repr() in CSV is exact
        np.testing.assert_array_equal(a.vel, b.vel)
        np.testing.assert_array_equal(a.s, b.s)


def test_single_npz_csv_without_vel_and_folder(tmp_path):
    t = np.arange(12) * 0.1
    pos = np.column_stack([t, t**2])
    np.savez(tmp_path / "a.npz", t=t, pos=pos)
    (tmp_path / "b.csv").write_text(
        "# a comment\nt,x0,x1\n" + "\n".join(f"{a},{b},{c}" for a, (b, c) in zip(t, pos))
    )
    (tmp_path / "notes.txt").write_text("ignored")
    demos = load_demonstrations(tmp_path)
    assert [d.source.endswith(n) for d, n in zip(demos, ("a.npz", "b.csv"))] == [True, True]
    assert all(d.vel is None and d.dim == 2 and len(d) == 12 for d in demos)
    X, Xdot, groups = stack_demonstrations(demos)
    assert X.shape == Xdot.shape == (24, 2)
    np.testing.assert_array_equal(groups, [0] * 12 + [1] * 12)
    # d/dt (t, t^2) = (1, 2t): the quadratic Savitzky-Golay derivative is exact here.
    np.testing.assert_allclose(Xdot[:12], np.column_stack([np.ones(12), 2 * t]), atol=1e-9)


def test_velocity_estimates_are_accurate_and_smoothed():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 200)
    true = np.column_stack([np.cos(t), -np.sin(t)])
    noisy = np.column_stack([np.sin(t), np.cos(t)]) + rng.normal(0, 1e-3, (200, 2))
    est = estimate_velocities(Demonstration.from_arrays(t, noisy), window=9).vel
    raw = np.gradient(noisy, t, axis=0)
    err_est = np.abs(est - true)[5:-5].mean()
    err_raw = np.abs(raw - true)[5:-5].mean()
    assert err_est < 0.01 and err_est < 0.5 * err_raw
    # Non-uniform time grid: gradient + moving average, still accurate.
    tn = np.sort(rng.uniform(0, 2 * np.pi, 300))
    tn = tn[np.r_[True, np.diff(tn) > 1e-4]]
    pos = np.column_stack([np.sin(tn), np.cos(tn)])
    vn = estimate_velocities(Demonstration.from_arrays(tn, pos), window=5).vel
    assert np.abs(vn - np.column_stack([np.cos(tn), -np.sin(tn)]))[5:-5].max() < 0.05


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(t=np.zeros((12, 1)), pos=np.zeros((12, 2))), r"'t' has shape \(12, 1\)"),
        (dict(t=np.arange(12.0), pos=np.zeros((11, 2))), r"'pos' has shape \(11, 2\)"),
        (dict(t=np.arange(5.0), pos=np.zeros((5, 2))), "5 points, at least 10"),
        (dict(t=np.r_[0, 1, 1, np.arange(3, 12)].astype(float), pos=np.zeros((12, 2))),
         r"strictly increasing; t\[1\] = 1.0 and t\[2\] = 1.0"),
        (dict(t=np.arange(12.0), pos=np.r_[np.zeros((11, 2)), [[np.nan, 0]]]),
         r"'pos' has a non-finite value .* index \(11, 0\)"),
        (dict(t=np.arange(12.0), pos=np.zeros((12, 2)), vel=np.zeros((12, 3))),
         r"'vel' has shape \(12, 3\), expected \(12, 2\)"),
        (dict(t=np.arange(12.0), pos=np.arange(24).reshape(12, 2) % 3 == 0),
         "'pos' holds booleans, expected real numbers"),
        (dict(t=np.arange(12.0), pos=np.zeros((12, 2)), vel=np.full((12, 2), np.inf)),
         "'vel' has a non-finite"),
    ],
)
def test_validation_errors(kwargs, match):
    with pytest.raises(DemonstrationError, match=match):
        Demonstration.from_arrays(source="demo.npz", **kwargs)


def _moving(d: int) -> np.ndarray:
    """12 points of a straight motion in d dimensions."""
    return np.outer(np.arange(12.0), np.ones(d))


def test_file_errors_name_file_and_array(tmp_path):
    t = np.arange(12.0)
    np.savez(tmp_path / "mixed.npz", t_0=t, pos_0=_moving(2), t_1=t,
             pos_1=_moving(3))
    with pytest.raises(DemonstrationError, match="mixed dimensions: .*demo 0.* d = 2, .*d = 3"):
        load_demonstrations(tmp_path / "mixed.npz")
    np.savez(tmp_path / "gap.npz", t_0=t, pos_0=_moving(2), t_2=t, pos_2=_moving(2))
    with pytest.raises(DemonstrationError, match=r"indices \[0, 2\] must run 0..1"):
        load_demonstrations(tmp_path / "gap.npz")
    np.savez(tmp_path / "nopos.npz", t_0=t, vel_0=_moving(2))
    with pytest.raises(DemonstrationError, match=r"nopos.npz\[demo 0\]: array 'pos_0' missing"):
        load_demonstrations(tmp_path / "nopos.npz")
    np.savez(tmp_path / "nothing.npz", q=t)
    with pytest.raises(DemonstrationError, match="no arrays 't' and 'pos'"):
        load_demonstrations(tmp_path / "nothing.npz")
    (tmp_path / "bad.csv").write_text("t,x0,x1\n" + "0,1,2\n" * 3 + "0.5,a,2\n")
    with pytest.raises(DemonstrationError, match=r"bad.csv: data row 4, column 'x0': 'a'"):
        load_demonstrations(tmp_path / "bad.csv")
    (tmp_path / "cols.csv").write_text("t,y0\n0,1\n")
    with pytest.raises(DemonstrationError, match="needs columns 't' and 'x0'"):
        load_demonstrations(tmp_path / "cols.csv")
    (tmp_path / "extra.csv").write_text("t,x0,speed\n0,1,2\n")
    with pytest.raises(DemonstrationError, match=r"unknown columns \['speed'\]"):
        load_demonstrations(tmp_path / "extra.csv")
    lines = "\n".join(f"{0 if i < 6 else 1},{i % 6},{i}" for i in range(12))
    (tmp_path / "short.csv").write_text("demo,t,x0\n" + lines + "\n")
    with pytest.raises(DemonstrationError, match=r"short.csv\[demo 0\]: 6 points, at least 10"):
        load_demonstrations(tmp_path / "short.csv")
    with pytest.raises(DemonstrationError, match="not found"):
        load_demonstrations(tmp_path / "missing.npz")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(DemonstrationError, match="expected .npz or .csv"):
        load_demonstrations(tmp_path / "x.json")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DemonstrationError, match="holds no .npz or .csv"):
        load_demonstrations(empty)


def test_mixed_dimensions_across_files(tmp_path):
    t = np.arange(12.0)
    np.savez(tmp_path / "a.npz", t=t, pos=_moving(2))
    np.savez(tmp_path / "b.npz", t=t, pos=_moving(3))
    with pytest.raises(DemonstrationError, match=r"a.npz has d = 2, .*b.npz has d = 3"):
        load_demonstrations(tmp_path)


def test_pickled_npz_is_refused(tmp_path):
    np.savez(tmp_path / "obj.npz", t=np.array([{}], dtype=object), pos=np.zeros((12, 2)))
    with pytest.raises(DemonstrationError, match="pickle"):
        load_demonstrations(tmp_path / "obj.npz")


def test_speed_dispersion_measures_speed_and_direction_at_one_place():
    """The same path at the same speed: no dispersion; the same path twice as slow: every
    match has |log speed ratio| = log 2 and the same direction; fewer than 2: an error."""
    from emds_lab.learning import Demonstration
    from emds_lab.learning.metrics import speed_dispersion

    t = np.linspace(0.0, 1.0, 101)
    pos = np.column_stack([np.cos(2.0 * t), np.sin(2.0 * t)])
    vel = np.column_stack([-2.0 * np.sin(2.0 * t), 2.0 * np.cos(2.0 * t)])
    fast = Demonstration.from_arrays(t, pos, vel)
    same = speed_dispersion([fast, fast])
    assert same["log_speed_ratio_median"] == 0.0 and same["angle_deg_median"] < 1e-6
    slow = Demonstration.from_arrays(2.0 * t, pos, 0.5 * vel)
    half = speed_dispersion([fast, slow])
    assert half["log_speed_ratio_median"] == pytest.approx(np.log(2.0), rel=1e-12)
    assert half["log_speed_ratio_mean"] == pytest.approx(np.log(2.0), rel=1e-12)
    assert half["angle_deg_median"] < 1e-6
    # estimated velocities where a demonstration has none
    est = speed_dispersion([Demonstration.from_arrays(t, pos), slow])
    assert est["log_speed_ratio_median"] == pytest.approx(np.log(2.0), rel=1e-3)
    with pytest.raises(ValueError, match="at least 2 demonstrations, got 1"):
        speed_dispersion([fast])
    with pytest.raises(ValueError, match=r"min_speed_fraction must be in \(0, 1\), got -0.1"):
        speed_dispersion([fast, slow], min_speed_fraction=-0.1)
    at_rest = Demonstration.from_arrays(t, pos, np.zeros_like(vel))
    with pytest.raises(ValueError, match="demonstrations at rest"):
        speed_dispersion([at_rest, at_rest])
    flat = Demonstration.from_arrays(t, np.column_stack([pos, t]), np.column_stack([vel, t]))
    with pytest.raises(ValueError, match=r"dimensions \[2, 3\]; expected one"):
        speed_dispersion([fast, flat])
