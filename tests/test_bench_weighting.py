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
    # the env's own streams are untouched: its 16 channels as without the wrapper
    plain = gym.make("RobotinoBox-v1")
    plain.reset(seed=5)
    np.testing.assert_array_equal(np.array(second)[:, :16], np.array([plain.step(i % 4)[0] for i in range(40)]))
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
    args = W.WeightingArgs(env_id=W.PUBLISHED_ENV, seeds=3, minutes=1.0)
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
        c = bins[(r.key or W.cell_key(r.cell), r.metric, r.seed)]
        rec = {"complete": True, "name": r.name, "config": r.config(), "code": {}, "wall_time_s": 1.0,
               "bins": {"collision": c, "motor_current": [x / 10 for x in c]}}
        (out / "runs" / f"{r.name}.json").write_text(json.dumps(rec))


def test_analysis_numbers_by_hand(tmp_path):
    # 20 minutes in one-minute bins of 120 epochs; two seeds; the default cell and distractors=8
    args = W.WeightingArgs(env_id=W.PUBLISHED_ENV, seeds=2, minutes=20.0, factors=("distractors",), out=tmp_path, quick=True)
    A = [0.04] * 20  # areas: 10 min 0.04, 20 min 0.04; under 0.05 from the first full window (epoch 1200)
    B = [0.10] * 10 + [0.02] * 10  # 0.10, 0.06; trailing mean 0.10 - 0.008 k <= 0.05 from k = 7: epoch 2040
    C = [0.05] * 20  # 0.05, 0.05; at the level counts: 1200
    D = [0.10] * 10 + [0.04] * 10  # 0.10, 0.07; 0.10 - 0.006 k <= 0.05 from k = 9: epoch 2280
    E = [0.0] * 10 + [0.2] * 5 + [0.0] * 5  # 0.00, 0.05; crosses at 1200 but the last window is 0.10: never
    bins = {("default", "correlation", 0): A, ("default", "euclidean", 0): B,
            ("default", "correlation", 1): E, ("default", "euclidean", 1): B,
            ("distractors=8", "correlation", 0): A, ("distractors=8", "euclidean", 0): C,
            ("distractors=8", "correlation", 1): B, ("distractors=8", "euclidean", 1): D}
    _fake(tmp_path, args, bins)
    result = W.analyse(args, reps=2000)
    assert result["horizons_min"] == [10.0, 20.0]
    d = result["factors"]["distractors"]["0"]
    assert d["default"]
    assert d["metrics"]["correlation"]["areas"]["collision"]["10"] == pytest.approx([0.04, 0.0])
    assert d["metrics"]["euclidean"]["areas"]["collision"]["20"] == pytest.approx([0.06, 0.06])
    e = d["effects"]["collision_auc20"]
    assert e["difference"] == pytest.approx(((0.04 - 0.06) + (0.05 - 0.06)) / 2)  # paired by seed
    assert (e["low"], e["high"]) == pytest.approx((-0.02, -0.01))  # two pairs: the interval is their range
    assert e["seeds_correlation_lower"] == 2 and e["p_improvement"] == 1.0
    assert d["effects"]["collision_auc10"]["difference"] == pytest.approx((-0.06 - 0.10) / 2)
    assert d["effects"]["motor_current_auc20"]["difference"] == pytest.approx(-0.0015)  # current = collision / 10
    # time to level: sustained, not the first crossing (E crosses at 1200 and comes back up: never, counted 2400)
    assert d["metrics"]["correlation"]["time_to_level_epochs"] == [1200, 2400]
    assert d["metrics"]["correlation"]["reached_level"] == [True, False]
    assert d["metrics"]["euclidean"]["time_to_level_epochs"] == [2040, 2040]
    assert d["effects"]["time_to_level"]["difference"] == pytest.approx(((1200 - 2040) + (2400 - 2040)) / 2)
    assert d["effects"]["time_to_level"]["p_improvement"] == 0.5  # sooner on seed 0, later on seed 1
    e8 = result["factors"]["distractors"]["8"]
    assert e8["metrics"]["euclidean"]["time_to_level_epochs"] == [1200, 2280]
    assert e8["effects"]["time_to_level"]["p_improvement"] == pytest.approx(0.75)  # a tie (1200) and 2040 < 2280
    f = e8["effects"]["collision_auc20"]
    # correlation lower on both seeds by 0.01: paired P = 1; across seeds (0.06 against 0.05) it would be 0.75
    assert f["difference"] == pytest.approx(-0.01) and (f["low"], f["high"]) == pytest.approx((-0.01, -0.01))
    assert (f["p_improvement"], f["p_low"], f["p_high"]) == (1.0, 1.0, 1.0)
    assert stats.probability_of_improvement(-np.array([0.04, 0.06]), -np.array([0.05, 0.07]))[0] == 0.75
    g = e8["effects"]["collision_auc10"]  # a tie (0.10 both) and a win: (0.5 + 1) / 2
    assert g["difference"] == pytest.approx(-0.005) and g["p_improvement"] == pytest.approx(0.75)
    md = W.report(result)
    assert "| distractors | 8 | 0.0500 / 0.0600 | -0.0100 [-0.0100, -0.0100] | 1.00 [1.00, 1.00] |" in md
    # time to level: the seeds that got there first; a never counted as 2400, so the mean is a lower bound (+)
    assert "| 1/2: 1800+ / 2/2: 2040 | -240 [" in md
    assert "| 2/2: 1620 / 2/2: 1740 | -120 [-240, +0]; 0.75 |" in md  # and the paired win rate (sooner)
    assert "paired win rate (corr lower)" in md and "not rliable's (unpaired) probability of improvement" in md


def test_floor_table_by_hand(tmp_path):
    """v2's floor factor, two seeds of 20 minutes: every floor but the table has correlation A and Euclidean B
    (as above), the table correlation C and Euclidean A; the table's columns are those areas and effects."""
    args = W.WeightingArgs(env_id="RobotinoBox-v2", seeds=2, minutes=20.0, factors=("floor",), out=tmp_path)
    A, B, C = [0.04] * 20, [0.10] * 10 + [0.02] * 10, [0.05] * 20
    bins = {(key, m, s): (C if m == "correlation" else A) if key == "floor=table" else (A if m == "correlation" else B)
            for key in ("default", "floor=gray", "floor=green", "floor=table") for m in W.METRICS for s in (0, 1)}
    _fake(tmp_path, args, bins)
    rows = W.floor_table(W.analyse(args, reps=500)).splitlines()
    assert rows[0].startswith("| floor | current (A), first 20 min: corr / Eucl | collision, first 20 min: corr / Eucl |")
    assert [r.split(" | ")[0] for r in rows[2:]] == ["| gray", "| green", "| brown (default)", "| table"]
    assert rows[4] == ("| brown (default) | 0.0040 / 0.0060 | 0.0400 / 0.0600 | -0.0200 [-0.0200, -0.0200] | "
                       "-0.0200 [-0.0200, -0.0200] | 1.00 [1.00, 1.00] | -0.0020 [-0.0020, -0.0020] | 2/2 / 2/2 |")
    assert rows[5] == ("| table | 0.0050 / 0.0040 | 0.0500 / 0.0400 | +0.0100 [+0.0100, +0.0100] | "
                       "+0.0100 [+0.0100, +0.0100] | 0.00 [0.00, 0.00] | +0.0010 [+0.0010, +0.0010] | 2/2 / 2/2 |")


def test_factor_table_names_each_study_by_hand(tmp_path):
    """factor_table: one factor's report rows from two studies, the first column naming the study."""
    args = W.WeightingArgs(env_id="RobotinoBox-v2", seeds=2, minutes=20.0, factors=("floor",), out=tmp_path)
    A, B = [0.04] * 20, [0.10] * 10 + [0.02] * 10
    bins = {(key, m, s): A if m == "correlation" else B
            for key in ("default", "floor=gray", "floor=green", "floor=table") for m in W.METRICS for s in (0, 1)}
    _fake(tmp_path, args, bins)
    result = W.analyse(args, reps=500)
    rows = W.factor_table([("one", result), ("two", result)], "floor").splitlines()
    assert rows[0].startswith("| study | level | collision, first 20 min: corr / Eucl | effect |")
    assert len(rows) == 2 + 2 * 4 and rows[1].startswith("|---|")
    assert rows[2].startswith("| one | gray | 0.0400 / 0.0600 | -0.0200 [-0.0200, -0.0200] | 1.00 [1.00, 1.00] |")
    assert rows[8].startswith("| two | brown (default) | 0.0400 / 0.0600 |")


def test_curve_points_are_five_minute_means_by_hand():
    # 80 one-minute bins: 16 points, each the mean of 5 bins, at minutes 5, 10, ..., 80
    x, y, per = W.curve_points(np.arange(80.0), 1.0)
    assert per == 5.0 and x.tolist() == [5.0 * i for i in range(1, 17)]
    assert y[:2].tolist() == [2.0, 7.0] and y[-1] == 77.0  # (0+1+2+3+4)/5, (5+...+9)/5, (75+...+79)/5
    # 52 bins of 1 minute: 10 points, the last 2 bins in none
    x, y, per = W.curve_points(np.arange(52.0), 1.0)
    assert x.size == 10 and x[-1] == 50.0 and y[-1] == 47.0
    # under 50 minutes: the bins themselves (49 one-minute bins; the quick run's bins of 7 epochs)
    x, y, per = W.curve_points(np.arange(49.0), 1.0)
    assert per == 1.0 and x.size == 49 and y[-1] == 48.0
    x, y, per = W.curve_points([0.5, 0.25, 0.0], 7 / 120)
    assert per == 7 / 120 and y.tolist() == [0.5, 0.25, 0.0] and x.tolist() == pytest.approx([7 / 120, 14 / 120, 21 / 120])


def test_collision_and_current_from_the_utility_terms_by_hand():
    # bumper term -1 = a collision epoch; motor_avg = -0.2 * (sum of three currents) -> mean current
    q = W.per_epoch({"utility_terms.bumper": np.array([-1.0, 0.0]), "utility_terms.motor_avg": np.array([-0.3, -0.06])})
    np.testing.assert_allclose(q["collision"], [1.0, 0.0])
    np.testing.assert_allclose(q["motor_current"], [0.5, 0.1])


def test_agent_knobs_reach_the_agent(tmp_path):
    """k and H bound the number of similar eSMCs: at most k per history length, H + 1 lengths."""
    most = {}
    for key, cell in (("default", W.DEFAULT), ("k=5", W.FACTORS["k"]["5"]), ("history=1", W.FACTORS["history"]["1"])):
        run = W.WeightingRun(cell, "correlation", 0, 80, 10)
        W.run_weighting(run, tmp_path)
        most[key] = np.loadtxt(tmp_path / "runs" / f"{run.name}.csv", delimiter=",", skiprows=1)[:, 5].max()
    assert most["k=5"] <= 5 * 4 and most["history=1"] <= 10 * 2
    assert most["default"] > 20


def test_analysis_refuses_missing_runs(tmp_path):
    args = W.WeightingArgs(env_id=W.PUBLISHED_ENV, seeds=2, minutes=2.0, factors=("k",), out=tmp_path)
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
    assert len(rec["bins"]["collision"]) == 8  # 60 epochs in eight bins of 7 (the last 4 epochs in none)
    csv = (out / "runs" / rec["files"]["csv"]).read_text().splitlines()
    assert len(csv) == 61 and csv[0].startswith("epoch,action,utility,collision")
    # the record's bins are the CSV's epochs, averaged
    col = np.loadtxt(out / "runs" / rec["files"]["csv"], delimiter=",", skiprows=1)[:, 3]
    np.testing.assert_allclose(rec["bins"]["collision"], col[:56].reshape(8, 7).mean(axis=1))
    capsys.readouterr()
    again = cli.main(argv)  # resume: nothing runs, same numbers
    assert "16 complete (skipped), 0 to run" in capsys.readouterr().out
    assert again["factors"] == result["factors"]
    for p in (out / "runs").glob("*.csv"):
        p.unlink()
    replot = cli.main(argv + ["--replot"])  # from the JSON records alone, as committed
    assert replot["factors"] == result["factors"]


def test_the_quick_mode_runs_its_three_cells(tmp_path):
    """``python -m benchmarks.paper weighting --quick`` as docs/weighting.md gives it: 2 seeds, 1 minute, the default
    cell, 8 distractors and 3 IR levels, both metrics, with its table and figures."""
    out = tmp_path / "q"
    result = cli.main(["weighting", "--quick", "--out", str(out), "--no-progress"])
    names = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert len(names) == 3 * 2 * 2
    assert {n.split("__")[1] for n in names} == {"default", "distractors=8", "ir_levels=3"}
    assert {n.split("__")[3] for n in names} == {"seed0", "seed1"} and all(n.endswith("__120ep.json") for n in names)
    assert {f: set(v) for f, v in result["factors"].items()} == {"distractors": {"0", "8"},
                                                                  "ir_levels": {"3", "continuous"}}
    for f in ("weighting.json", "weighting.md", "weighting.png", "weighting_curves.png"):
        assert (out / f).stat().st_size > 0


PUBLISHED = Path(__file__).resolve().parents[1] / "assets" / "data" / "weighting"


def test_published_study_is_complete_and_replots_to_its_table():
    """The numbers of docs/weighting.md: ``assets/data/weighting`` holds every run of the full study (20 cells x 10 seeds
    x 2 metrics, 80 minutes; JSON records without the per-epoch CSVs), made by one code version, and
    ``--replot`` of them gives the committed ``weighting.json``, whose effects that page quotes."""
    committed = json.loads((PUBLISHED / "weighting.json").read_text())
    args = W.WeightingArgs(env_id=W.PUBLISHED_ENV, seeds=10, out=PUBLISHED)
    runs = W.plan(args)
    assert len(runs) == 400
    assert sorted(p.stem for p in (PUBLISHED / "runs").glob("*.json")) == sorted(r.name for r in runs)
    assert not list((PUBLISHED / "runs").glob("*.csv"))
    result = W.analyse(args)  # loads every record; raises if one is missing or incomplete
    assert len(result["codes"]) == 1
    assert {len(m["curves"]["collision"]) for levels in result["factors"].values() for v in levels.values()
            for m in v["metrics"].values()} == {80}  # whole 80-minute runs in one-minute bins
    _assert_close(json.loads(json.dumps(result["factors"], default=float)), committed["factors"])
    assert result["seeds"] == committed["seeds"] == list(range(10))
    assert W.report(result) == (PUBLISHED / "weighting.md").read_text()
    page = (PUBLISHED.parents[2] / "docs" / "weighting.md").read_text()
    for factor, level, key in [("k", "10", "collision_auc20"), ("distractors", "4", "collision_auc20"),
                               ("distractors", "2", "collision_auc80"), ("distractors", "4", "collision_auc80"),
                               ("distractors", "8", "collision_auc80"), ("k", "20", "collision_auc20"),
                               ("window", "25", "collision_auc10"), ("window", "25", "collision_auc20"),
                               ("window", "25", "collision_auc80"), ("ir_levels", "3", "collision_auc10"),
                               ("ir_levels", "10", "motor_current_auc20"), ("history", "2", "motor_current_auc10")]:
        e = committed["factors"][factor][level]["effects"][key]
        quoted = f"{e['difference']:+.4f} [{e['low']:+.4f}, {e['high']:+.4f}]"
        assert quoted in " ".join(page.split()), (factor, level, key, quoted)


def _assert_close(got, want, where="factors"):
    """Equal structure and strings; numbers equal to 1e-9 (a NumPy release may sum in another order)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), where
        for k in want:
            _assert_close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want)):
            _assert_close(g, w, f"{where}[{i}]")
    elif isinstance(want, (int, float)) and not isinstance(want, bool):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12), where
    else:
        assert got == want, where


def test_weighting_refuses_figures_one_seed_and_a_negative_seed(tmp_path):
    for argv in (["weighting", "fig4"], ["fig4", "weighting"], ["weighting", "--seeds", "1", "--out", str(tmp_path)],
                 ["weighting", "--first-seed", "-1", "--out", str(tmp_path)]):
        with pytest.raises(SystemExit):
            cli.main(argv)
    assert not (tmp_path / "runs").exists()


def test_an_output_folder_named_like_a_command_is_a_folder(tmp_path):
    out = tmp_path / "weighting"
    args, options = cli.parse_weighting(["weighting", "--out", str(out), "--quick"])
    assert args.out == out and args.quick and options["replot"] is False
    assert cli.parse_args(["fig4", "--out", "weighting"]).out == Path("weighting")


def test_the_agent_takes_the_channel_names_of_the_wrapper_that_adds_them():
    from esmc_agent import ESMCAgent

    agent = ESMCAgent(DistractorChannels(gym.make("RobotinoBox-v1"), 2), seed=0)
    assert agent.channel_names[-3:] == ("IR9", "D1", "D2")
    quantized = ESMCAgent(W.make_env(W.FACTORS["ir_levels"]["3"], 10), seed=0)  # no names of its own: the env's
    assert quantized.channel_names == tuple(robotino_env.CHANNEL_NAMES)


def test_the_study_around_a_v2_floor_has_the_same_cells_on_that_floor(tmp_path):
    """study("RobotinoBox-v2", "gray"): the published study's factors and levels, every cell on gray
    except the drive factor's other level (RobotinoBox-v1, which has no floors); run names as the
    published study's; the command line puts each floor in its own folder and refuses a floor off v2."""
    base, factors = W.study("RobotinoBox-v2", "gray")
    assert base == W.Cell(env_id="RobotinoBox-v2", env_kwargs=(("surface", "gray"),))
    assert {f: list(levels) for f, levels in factors.items() if f not in ("drive", "floor")} == {
        f: list(levels) for f, levels in W.FACTORS.items() if f != "drive"}
    assert factors["drive"] == {"v2": base, "v1": W.Cell(env_id="RobotinoBox-v1")}
    cells = [c for f, levels in factors.items() for c in levels.values() if f not in ("drive", "floor")]
    assert all(c.env_id == "RobotinoBox-v2" and ("surface", "gray") in c.env_kwargs for c in cells)
    assert factors["ir_noise"]["0"].env_kwargs == (("surface", "gray"), ("ir_noise", 0.0))
    args = W.WeightingArgs(env_id="RobotinoBox-v2", surface="gray", factors=tuple(W.FACTORS))
    runs = W.plan(args)
    published = W.plan(W.WeightingArgs(env_id=W.PUBLISHED_ENV))
    assert [r.name for r in runs] == [r.name.replace("drive=v0", "drive=v1") for r in published]
    assert W.study() == (W.DEFAULT, W.FACTORS) and W.DEFAULT.env_id == "RobotinoBox-v1"
    parsed, _ = cli.parse_weighting(["weighting", "--env", "RobotinoBox-v2", "--surface", "gray"])
    assert parsed.out == Path("results/weighting-RobotinoBox-v2-gray") and parsed.surface == "gray"
    for bad in (["--env", "RobotinoBox-v1", "--surface", "gray"], ["--env", "RobotinoBox-v2", "--surface", "carpet"]):
        with pytest.raises(SystemExit):
            cli.parse_weighting(["weighting", *bad])
    # v3: the same study, its drive factor against v2, the floor factor on v3's floors
    base3, factors3 = W.study("RobotinoBox-v3", "table")
    assert factors3["drive"] == {"v3": base3, "v2": W.Cell(env_id="RobotinoBox-v2", env_kwargs=(("surface", "table"),))}
    assert W.study("RobotinoBox-v3")[1]["drive"]["v2"] == W.Cell(env_id="RobotinoBox-v2")  # no floor given: each default
    assert factors3["floor"]["gray"] == W.Cell(env_id="RobotinoBox-v3", env_kwargs=(("surface", "gray"),))
    # v4: its drive factor against v3, on the same floor; the floor factor on v4's floors
    base4, factors4 = W.study("RobotinoBox-v4", "green")
    assert factors4["drive"] == {"v4": base4, "v3": W.Cell(env_id="RobotinoBox-v3", env_kwargs=(("surface", "green"),))}
    assert factors4["floor"]["table"] == W.Cell(env_id="RobotinoBox-v4", env_kwargs=(("surface", "table"),))
    assert factors3["floor"]["table"] is base3 and base3.env_kwargs == (("surface", "table"),)
    parsed, _ = cli.parse_weighting(["weighting", "--env", "RobotinoBox-v3", "--surface", "green"])
    assert parsed.surface == "green" and parsed.env_id == "RobotinoBox-v3"


def test_a_quick_study_on_a_v2_floor_runs_there(tmp_path):
    """--quick on gray: its runs' envs are RobotinoBox-v2 on gray (the record's cell), and the table's
    default row is the gray cell."""
    out = tmp_path / "gray"
    result = cli.main(["weighting", "--quick", "--env", "RobotinoBox-v2", "--surface", "gray", "--out", str(out),
                       "--no-progress"])
    record = json.loads((out / "runs" / "weighting__default__correlation__seed0__120ep.json").read_text())
    assert record["config"]["cell"]["env_id"] == "RobotinoBox-v2"
    assert record["config"]["cell"]["env_kwargs"] == {"surface": "gray"}
    assert result["env_id"] == "RobotinoBox-v2" and result["surface"] == "gray"
    assert result["factors"]["distractors"]["0"]["default"] and result["factors"]["distractors"]["0"]["cell"] == "default"


def test_v2s_floor_factor_is_the_default_cell_on_each_floor():
    """RobotinoBox-v2's study has a floor factor, v1's has none (its published runs keep their names):
    each level is the default cell on that floor, the study's own floor is the default cell itself
    (shared, not run twice), and the env built for a level drives on that floor."""
    assert "floor" not in W.FACTORS
    base, factors = W.study("RobotinoBox-v2")
    assert base == W.Cell(env_id="RobotinoBox-v2") and list(factors["floor"]) == ["gray", "green", "brown", "table"]
    assert factors["floor"]["brown"] == base  # v2's default floor
    assert factors["floor"]["table"] == W.Cell(env_id="RobotinoBox-v2", env_kwargs=(("surface", "table"),))
    gray_base, gray = W.study("RobotinoBox-v2", "gray")
    assert gray["floor"]["gray"] == gray_base and gray["floor"]["brown"].env_kwargs == (("surface", "brown"),)
    runs = W.plan(W.WeightingArgs(env_id="RobotinoBox-v2", factors=("floor",), seeds=2, minutes=1.0))
    assert sorted({r.key for r in runs}) == ["default", "floor=gray", "floor=green", "floor=table"]
    assert len(runs) == 4 * 2 * 2
    env = W.make_env(factors["floor"]["table"], 10)
    try:
        assert env.unwrapped.surface == "table"
    finally:
        env.close()
    with pytest.raises(SystemExit):
        cli.parse_weighting(["weighting", "--env", "RobotinoBox-v1", "--factors", "floor"])


def test_defaults_are_v2s_and_a_replot_reads_the_folders_study(tmp_path):
    """A new study runs on RobotinoBox-v2 with every one of its factors; ``--replot`` of a folder takes the
    env, floor, factors and seeds from its weighting.json (the published v1 folder, whose config
    predates the env field, from its default cell's run record), so no flag has to repeat them."""
    args, _ = cli.parse_weighting(["weighting"])
    assert args.env_id == "RobotinoBox-v2" and args.factors == tuple(W.study("RobotinoBox-v2")[1])
    args, _ = cli.parse_weighting(["weighting", "--replot", "--out", str(PUBLISHED)])
    assert (args.env_id, args.surface, args.factors, args.seeds) == (W.PUBLISHED_ENV, None, tuple(W.FACTORS), 10)
    assert args.out == PUBLISHED
    folder = tmp_path / "gray"
    folder.mkdir()
    (folder / "weighting.json").write_text(json.dumps({"config": {
        "seeds": 3, "first_seed": 2, "minutes": 5.0, "factors": ["floor"], "level": 0.1,
        "env_id": "RobotinoBox-v2", "surface": "gray"}}))
    args, _ = cli.parse_weighting(["weighting", "--replot", "--out", str(folder)])
    assert (args.env_id, args.surface, args.factors, args.seeds, args.first_seed, args.minutes, args.level) == \
        ("RobotinoBox-v2", "gray", ("floor",), 3, 2, 5.0, 0.1)
    args, _ = cli.parse_weighting(["weighting", "--replot", "--out", str(folder), "--seeds", "2"])
    assert args.seeds == 2 and args.out == folder


#: the published RobotinoBox-v2 studies: folder -> (floor, factors, runs)
PUBLISHED_V2 = {"weighting-v2": (None, ("floor", "distractors"), 140),
                "weighting-v2-table": ("table", ("distractors",), 80)}


@pytest.mark.parametrize("name", list(PUBLISHED_V2))
def test_published_v2_study_is_complete_and_replots_to_its_tables(name):
    """A published RobotinoBox-v2 study holds every run of its factors (10 seeds x 2 metrics, 80 minutes;
    JSON records only), made by one code version; its ``--replot`` (env, floor and factors read from the
    folder) gives the committed ``weighting.json`` and ``weighting.md``."""
    folder = PUBLISHED.parent / name
    surface, factors, n = PUBLISHED_V2[name]
    committed = json.loads((folder / "weighting.json").read_text())
    args, _ = cli.parse_weighting(["weighting", "--replot", "--out", str(folder)])
    assert (args.env_id, args.surface, args.factors, args.seeds, args.minutes) == ("RobotinoBox-v2", surface, factors, 10, 80.0)
    runs = W.plan(args)
    assert len(runs) == n
    assert sorted(p.stem for p in (folder / "runs").glob("*.json")) == sorted(r.name for r in runs)
    assert not list((folder / "runs").glob("*.csv"))
    result = W.analyse(args)
    assert len(result["codes"]) == 1 and result["seeds"] == committed["seeds"] == list(range(10))
    _assert_close(json.loads(json.dumps(result["factors"], default=float)), committed["factors"])
    assert W.report(result) == (folder / "weighting.md").read_text()


def test_the_docs_v2_tables_are_the_committed_studies():
    """docs/weighting.md's floor table is ``floor_table`` of the committed v2 study, its distractor table
    ``factor_table`` of the brown and table studies' distractor rows."""
    page = (PUBLISHED.parents[2] / "docs" / "weighting.md").read_text()

    def block(marker):
        text = page.split(f"<!-- {marker} -->\n", 1)[1].split(f"<!-- /{marker} -->", 1)[0]
        return [line for line in text.splitlines() if line.startswith("|")]

    brown = json.loads((PUBLISHED.parent / "weighting-v2" / "weighting.json").read_text())
    assert block("weighting-v2-floors") == W.floor_table(brown).splitlines()
    table = json.loads((PUBLISHED.parent / "weighting-v2-table" / "weighting.json").read_text())
    assert block("weighting-v2-distractors") == \
        W.factor_table([("brown", brown), ("table", table)], "distractors").splitlines()


def test_replot_finds_a_floors_folder_and_a_run_never_overwrites_another_study(tmp_path, monkeypatch):
    """Without --out, --replot looks where the run went (<out>-<ID>[-<floor>] for another env or floor) and
    takes that folder's study, a quick one included; a run in a folder holding another env's or floor's
    study is refused before anything runs (run names carry no env, so it would overwrite them); factors
    the env's study does not have are refused, in WeightingArgs too."""
    monkeypatch.chdir(tmp_path)

    def store(folder, **config):
        Path(folder).mkdir(parents=True)
        (Path(folder) / "weighting.json").write_text(json.dumps({"config": config}))

    store("results/weighting-RobotinoBox-v2-gray", env_id="RobotinoBox-v2", surface="gray", factors=["k"], seeds=3)
    args, _ = cli.parse_weighting(["weighting", "--surface", "gray", "--replot"])
    assert (args.out, args.factors, args.seeds) == (Path("results/weighting-RobotinoBox-v2-gray"), ("k",), 3)
    store("results/weighting-quick", env_id="RobotinoBox-v2", surface=None, quick=True, seeds=2, minutes=1.0,
          factors=list(W.QUICK_FACTORS))
    args, _ = cli.parse_weighting(["weighting", "--replot", "--out", "results/weighting-quick"])
    assert args.quick and len(W.plan(args)) == 3 * 2 * 2  # the quick study's two levels a factor, not all of them
    store("results/weighting", env_id="RobotinoBox-v1", seeds=10, factors=list(W.FACTORS))
    args, _ = cli.parse_weighting(["weighting", "--seeds", "2", "--minutes", "0.1", "--no-progress"])
    with pytest.raises(SystemExit, match="holds the study of --env RobotinoBox-v1 --out results/weighting"):
        W.main(args, progress=False)
    assert not Path("results/weighting/runs").exists()
    with pytest.raises(ValueError, match="RobotinoBox-v1 has no factor floor"):
        W.WeightingArgs(env_id="RobotinoBox-v1", factors=("floor",))
