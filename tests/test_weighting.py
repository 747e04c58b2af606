"""python -m benchmarks.paper weighting: the distractor wrapper, the cells, the analysis by hand, the quick run."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import robotino_env  # noqa: F401
from benchmarks import stats
from benchmarks.paper import cli
from benchmarks.paper import weighting as W
from robotino_env.wrappers import DistractorChannels


# ------------------------------------------------------------------------------------------ the wrapper
def test_distractors_are_appended_in_bounds_named_and_seeded():
    env = DistractorChannels(gym.make("RobotinoBox-v1"), 4)
    assert env.observation_space.shape == (20,)
    assert env.channel_names[16:] == ("D1", "D2", "D3", "D4") and env.channel_names[0] == "bumper"
    np.testing.assert_array_equal(env.observation_space.low[16:], 0.0)
    np.testing.assert_array_equal(env.observation_space.high[16:], 1.0)
    obs, _ = env.reset(seed=5)
    first = [obs] + [env.step(i % 4)[0] for i in range(40)]
    env.reset(seed=5)
    again = [env.unwrapped.reset(seed=5)[0]]  # the env's own observation is unchanged by the wrapper
    np.testing.assert_array_equal(again[0], first[0][:16])
    env.reset(seed=5)
    second = [env.step(i % 4)[0] for i in range(40)]
    np.testing.assert_array_equal(np.array(first[1:]), np.array(second))  # same seed, same distractors
    d = np.array(first)[:, 16:]
    assert all(env.observation_space.contains(o) for o in first)
    # uniform on [0, 1]: 164 draws, mean 0.5 and variance 1/12 within a few standard errors
    assert abs(d.mean() - 0.5) < 3 * np.sqrt(1 / 12 / d.size)
    assert abs(d.var() - 1 / 12) < 0.02
    # a stream of its own: not the env's generator seeded with the same seed (PCG64 of SeedSequence(5))
    assert not np.allclose(d[0], np.random.default_rng(5).uniform(0.0, 1.0, 4).astype(np.float32))
    # independent of the channels: no correlation with IR1 beyond chance over these epochs
    assert abs(np.corrcoef(d[:, 0], np.array(first)[:, 7])[0, 1]) < 0.5


def test_normal_distractors_are_clipped_around_a_half():
    env = DistractorChannels(gym.make("RobotinoBox-v1"), 8, distribution="normal")
    env.reset(seed=0)
    d = np.array([env.step(0)[0][16:] for _ in range(30)])
    assert d.min() >= 0.0 and d.max() <= 1.0
    assert abs(d.mean() - 0.5) < 0.05 and abs(d.std() - 1 / 6) < 0.04


@pytest.mark.parametrize("kwargs, error", [({"n": 0}, ValueError), ({"n": True}, ValueError), ({"n": 2.0}, ValueError),
                                           ({"n": 2, "distribution": "cauchy"}, ValueError)])
def test_bad_distractor_arguments(kwargs, error):
    with pytest.raises(error):
        DistractorChannels(gym.make("RobotinoBox-v1"), **kwargs)


# ------------------------------------------------------------------------------------------ the cells
def test_every_cell_changes_one_thing_from_the_default():
    assert all(W.DEFAULT in levels.values() for levels in W.FACTORS.values())
    keys = set()
    for factor, levels in W.FACTORS.items():
        for label, cell in levels.items():
            if cell == W.DEFAULT:
                continue
            d, base = cell.to_dict(), W.DEFAULT.to_dict()
            changed = [k for k in d if d[k] != base[k]]
            assert len(changed) == 1, (factor, label, changed)
            key = W.cell_key(cell)
            assert key.startswith(factor + "=") and key not in keys
            keys.add(key)
    assert len(keys) == 19  # 20 cells with the default


def test_cells_build_the_envs_they_say():
    env = W.make_env(W.FACTORS["distractors"]["8"], 10)
    assert env.observation_space.shape == (24,)
    env = W.make_env(W.FACTORS["ir_levels"]["3"], 10)
    assert env.observation_space.high[7:16].tolist() == [2.0] * 9
    env = W.make_env(W.FACTORS["arena"]["2x area"], 10)
    length, width = env.unwrapped.arena_size
    assert length * width == pytest.approx(2 * 1.5 * 0.9, rel=1e-3)
    assert W.make_env(W.FACTORS["drive"]["v0"], 10).unwrapped.drive.name == "v0"
    assert W.make_env(W.FACTORS["accel_vibration"]["2 m/s^2"], 10).unwrapped.accel_noise == 2.0


def test_plan_shares_the_default_cell_and_pairs_the_metrics():
    args = W.WeightingArgs(seeds=3, minutes=1.0)
    runs = W.plan(args)
    assert len(runs) == 20 * 2 * 3
    assert len({r.name for r in runs}) == len(runs)
    by = {(r.cell, r.seed): sorted(x.metric for x in runs if (x.cell, x.seed) == (r.cell, r.seed)) for r in runs}
    assert all(v == ["correlation", "euclidean"] for v in by.values())
    assert runs[0].config()["agent"]["metric"] == "correlation"
    k20 = next(r for r in runs if r.cell == W.FACTORS["k"]["20"])
    assert k20.config()["agent"]["k"] == 20


# ------------------------------------------------------------------------------------ analysis by hand
def _fake(out: Path, args: W.WeightingArgs, bins: dict[tuple[str, str, int], list[float]]) -> None:
    """Complete records with chosen collision bins (current bins = collision / 10)."""
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for r in W.plan(args):
        c = bins[(W.cell_key(r.cell), r.metric, r.seed)]
        rec = {"complete": True, "name": r.name, "config": r.config(), "code": {}, "wall_time_s": 1.0,
               "bins": {"collision": c, "motor_current": [x / 10 for x in c]}}
        (out / "runs" / f"{r.name}.json").write_text(json.dumps(rec))


def test_analysis_numbers_by_hand(tmp_path):
    # 20 minutes, one-minute bins; two seeds; the default cell and distractors=8
    args = W.WeightingArgs(seeds=2, minutes=20.0, factors=("distractors",), out=tmp_path, quick=True)
    low, high = [0.04] * 20, [0.10] * 10 + [0.02] * 10
    bins = {("default", "correlation", 0): low, ("default", "euclidean", 0): high,
            ("default", "correlation", 1): high, ("default", "euclidean", 1): high,
            ("distractors=8", "correlation", 0): low, ("distractors=8", "euclidean", 0): low,
            ("distractors=8", "correlation", 1): low, ("distractors=8", "euclidean", 1): high}
    _fake(tmp_path, args, bins)
    result = W.analyse(args, reps=2000)
    assert result["horizons_min"] == [10.0, 20.0]
    d = result["factors"]["distractors"]["0"]
    assert d["default"]
    # areas: low 0.04 over 10 and 20 min; high 0.10 over 10 min, (10 * 0.10 + 10 * 0.02) / 20 = 0.06 over 20
    assert d["metrics"]["correlation"]["areas"]["collision"]["10"] == pytest.approx([0.04, 0.10])
    assert d["metrics"]["euclidean"]["areas"]["collision"]["20"] == pytest.approx([0.06, 0.06])
    e = d["effects"]["collision_auc20"]
    assert e["difference"] == pytest.approx(((0.04 - 0.06) + 0.0) / 2)  # paired by seed
    assert e["seeds_correlation_lower"] == 1 and e["seeds"] == 2
    # P(corr lower): corr areas (0.04, 0.06) against Eucl (0.06, 0.06): two wins, two ties -> (1 + 1 + 0.5 + 0.5) / 4
    assert e["p_improvement"] == pytest.approx(0.75)
    assert d["effects"]["motor_current_auc20"]["difference"] == pytest.approx(-0.001)
    e8 = result["factors"]["distractors"]["8"]["effects"]["collision_auc10"]
    assert e8["difference"] == pytest.approx((0.0 + (0.04 - 0.10)) / 2)
    assert e8["p_improvement"] == pytest.approx(stats.probability_of_improvement(-np.array([0.04, 0.04]),
                                                                                 -np.array([0.04, 0.10]))[0])
    assert e8["p_improvement"] == pytest.approx((0.5 + 1 + 0.5 + 1) / 4)
    # time to level 0.05 with a 10-minute window: low is under it from the first full window (epoch 1200);
    # high's trailing mean is 0.10 up to minute 10, then (k * 0.02 + (10 - k) * 0.10) / 10 <= 0.05 from k = 7
    ttl = d["metrics"]["euclidean"]["time_to_level_epochs"]
    assert ttl == [17 * 120, 17 * 120]
    assert d["metrics"]["correlation"]["time_to_level_epochs"] == [10 * 120, 17 * 120]
    md = W.report(result)
    assert "| distractors | 8 | 0.0400 / 0.0500 | -0.0100 [" in md  # first 20 min: 0.04 / mean(0.04, 0.06)
    assert "1620 (2/2) / 2040 (2/2)" in md  # time to level: mean of 1200 and 2040 / 2040


def test_analysis_refuses_missing_runs(tmp_path):
    args = W.WeightingArgs(seeds=2, minutes=2.0, factors=("k",), out=tmp_path)
    with pytest.raises(FileNotFoundError, match="run them first"):
        W.analyse(args)


# ------------------------------------------------------------------------------------------ end to end
def test_quick_study_runs_resumes_and_replots(tmp_path, capsys):
    out = tmp_path / "w"
    argv = ["weighting", "--factors", "distractors", "--seeds", "2", "--minutes", "0.5", "--out", str(out),
            "--no-progress", "--jobs", "2"]
    result = cli.main(argv)
    names = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert len(names) == 4 * 2 * 2  # 4 levels, 2 metrics, 2 seeds
    for f in ("weighting.json", "weighting.md", "weighting.png", "weighting_curves.png"):
        assert (out / f).stat().st_size > 0
    rec = json.loads((out / "runs" / names[0]).read_text())
    assert len(rec["bins"]["collision"]) == 4  # 60 epochs in bins of 15
    csv = (out / "runs" / rec["files"]["csv"]).read_text().splitlines()
    assert len(csv) == 61 and csv[0].startswith("epoch,action,utility,collision")
    # the record's bins are the CSV's epochs, averaged
    col = np.loadtxt(out / "runs" / rec["files"]["csv"], delimiter=",", skiprows=1)[:, 3]
    np.testing.assert_allclose(rec["bins"]["collision"], col.reshape(4, 15).mean(axis=1))
    capsys.readouterr()
    again = cli.main(argv)  # resume: nothing runs, same numbers
    assert "16 complete (skipped), 0 to run" in capsys.readouterr().out
    assert again["factors"] == result["factors"]
    for p in (out / "runs").glob("*.csv"):
        p.unlink()
    replot = cli.main(argv + ["--replot"])  # from the JSON records alone, as committed
    assert replot["factors"] == result["factors"]


def test_weighting_refuses_figures_and_one_seed(tmp_path):
    with pytest.raises(SystemExit):
        cli.main(["weighting", "fig4"])
    with pytest.raises(SystemExit):
        cli.main(["weighting", "--seeds", "1", "--out", str(tmp_path)])
