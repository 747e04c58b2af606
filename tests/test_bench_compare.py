"""python -m benchmarks.compare: the --quick smoke run end to end, fair checkpoints, resume with the code
hash, replot that never changes a number, saved models evaluated again, parallel jobs, seeding."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import compare, sweep
from benchmarks.compare.config import EVAL_MODES

ROOT = Path(__file__).resolve().parents[1]
GROUPS = [("esmc", "plain", "paper"), ("esmc-euclidean", "plain", "paper"), ("esmc-exact", "plain", "paper"),
          ("mfec", "plain", "paper")] + [
    (algo, inp, "zoo") for algo in ("ppo", "dqn") for inp in ("plain", "stack")  # quick: the zoo set only
] + [("random", "plain", "none")]
QUICK = compare.QUICK
BUDGET, CP = QUICK["steps"], QUICK["checkpoints"][0]
SMALL = ["--steps", "64", "--bin", "16", "--window", "32", "--checkpoints", "32", "--seeds", "2", "--eval-episodes", "2",
         "--eval-steps", "8", "--bootstrap-reps", "200", "--no-progress"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "quick"
    proc = subprocess.run([sys.executable, "-m", "benchmarks.compare", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=1800)  # a loaded 2-core machine: 8 min seen
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, proc.stdout


_RUN_FIELDS = ("env_id", "agent", "input", "hyperparams", "seed", "steps", "bin", "eval_at", "eval_episodes",
               "eval_steps", "history")


def _name(agent, inp, hp, seed, steps, env="RobotinoBox-v2"):
    return f"{env}__{agent}__{inp}__{hp}__seed{seed}__{steps}"


def test_quick_writes_tables_figures_runs_models_and_settings(quick_run):
    out, stdout = quick_run
    md = (out / "results.md").read_text()
    for agent, inp, hp in GROUPS:
        # a row in each checkpoint's table, in the learning-speed table (one horizon: the budget) and the cost table
        assert sum(line.startswith(f"| {agent} | {inp} | {hp} |") for line in md.splitlines()) == 4, (agent, inp, hp)
    for head in (f"## Checkpoint {CP} steps", f"## Checkpoint {BUDGET} steps", "sustained", "## eSMC against every other row",
                 f"### Within {BUDGET} steps"):
        assert head in md
    for png in ("curves.png", "profile.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    settings = json.loads((out / "sweep.json").read_text())["settings"]
    assert settings["window"] == QUICK["window"] and settings["checkpoints"] == [CP]

    runs = out / "runs"
    n_main, n_fitted = len(GROUPS) * QUICK["seeds"], 4 * QUICK["seeds"]  # SB3: a run of the checkpoint's budget
    assert len(list(runs.glob("*.csv"))) == n_main + n_fitted
    for path in runs.glob("*.json"):
        record = json.loads(path.read_text())
        cfg = record["config"]
        with open(runs / record["files"]["csv"]) as f:
            rows = list(csv.reader(f))
        assert rows[0] == ["step", "collision_rate", "motor_current", "utility"]
        data = np.array(rows[1:], float)
        np.testing.assert_array_equal(data[:, 0], np.arange(1, cfg["steps"] // cfg["bin"] + 1) * cfg["bin"])
        assert np.all((data[:, 1] >= 0) & (data[:, 1] <= 1)) and np.all((data[:, 2] >= 0) & (data[:, 2] <= 2))
        assert np.all((data[:, 3] >= -3.8) & (data[:, 3] <= 0))
        assert record["extra"].get("sb3_num_timesteps", cfg["steps"]) == cfg["steps"]  # the budget exactly
        assert cfg["eval_at"] == ([CP, BUDGET] if cfg["steps"] == BUDGET else [cfg["steps"]])
        assert sweep.code_hashes(record["code"]) == sweep.code_hashes(
            sweep.code_fingerprint(compare.CompareRun(**{k: v for k, v in cfg.items() if k in _RUN_FIELDS})))
        sb3 = {"stable-baselines3", "torch"} <= set(record["code"]["libraries"]["versions"])
        assert sb3 == (cfg["agent"] in ("ppo", "dqn"))
        for c in cfg["eval_at"]:
            ev = record["eval"][str(c)]
            assert ev["seeds"] == [1_000_000 + 1000 * cfg["seed"] + e for e in range(QUICK["eval_episodes"])]
            for mode in EVAL_MODES:
                assert ev[mode]["steps"] == QUICK["eval_steps"] * QUICK["eval_episodes"]
            if cfg["agent"] != "random":
                assert (runs / f"{path.stem}.model{c}.zip").stat().st_size > 0
        assert record["wall_time_s"]["warmup"] >= 0 and record["wall_time_s"]["learn"] > 0
    ppo = json.loads((runs / f"{_name('ppo', 'stack', 'zoo', 1, BUDGET)}.json").read_text())
    assert ppo["n_envs"] == 8 and ppo["config"]["agent_params"]["n_steps"] == 32

    summary = json.loads((out / "summary.json").read_text())
    assert summary["checkpoints"] == [CP, BUDGET]
    for g in summary["groups"]:
        sources = {c: g["checkpoints"][str(c)]["source"] for c in (CP, BUDGET)}
        early = "fitted" if g["agent"] in ("ppo", "dqn") else "schedule-free"
        assert sources == {CP: early, BUDGET: "budget"}, g["agent"]
        e = g["checkpoints"][str(BUDGET)]["trailing"]["collision_rate"]
        assert e["low"] <= e["iqm"] <= e["high"]
        assert g["sustained"]["runs"] == QUICK["seeds"] and g["sustained"]["iqm"] >= g["first_crossing"]["iqm"]
        # one speed horizon, the budget: the long runs' own (SB3's schedules were set for it, but its
        # learning speed within it is still schedule-bound: its exploration decays over part of it)
        assert g["speed"][str(BUDGET)]["source"] == ("schedule-bound" if g["agent"] in ("ppo", "dqn") else "budget")
    rows = {(r["esmc"], r["other"]) for r in summary["comparisons"]}
    assert ("esmc", "esmc-euclidean") in rows and ("esmc", "ppo plain zoo") in rows and len(rows) == 3 * (len(GROUPS) - 1)


def test_every_agent_starts_from_the_same_pose(quick_run):
    """DQN-zoo does not learn before step 1,000 and acts with its action space's seeded draws, as the
    random agent does: on the same first pose their curves are the same, bin for bin."""
    runs = quick_run[0] / "runs"
    for seed in range(QUICK["seeds"]):
        rnd = np.loadtxt(runs / f"{_name('random', 'plain', 'none', seed, BUDGET)}.csv", delimiter=",", skiprows=1)
        dqn = np.loadtxt(runs / f"{_name('dqn', 'plain', 'zoo', seed, BUDGET)}.csv", delimiter=",", skiprows=1)
        np.testing.assert_array_equal(dqn, rnd)


def test_first_reset_of_sb3_envs_uses_the_run_seed():
    from benchmarks.baselines import load_hyperparams, make_env, make_sb3

    model, n_envs = make_sb3("ppo", load_hyperparams("ppo", "zoo"), "RobotinoBox-v1", "plain", seed=3)
    obs = model.env.reset()  # what learn() does first
    for i in (0, 1, 7):
        expected, _ = make_env("RobotinoBox-v1", "plain").reset(seed=3 + 1000 * i)
        np.testing.assert_array_equal(obs[i], expected)


def test_rerun_skips_complete_runs_and_redoes_missing_or_other_code(quick_run, capsys):
    out, _ = quick_run
    runs = out / "runs"
    n = len(GROUPS) * QUICK["seeds"] + 4 * QUICK["seeds"]
    before = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    compare.main(["--quick", "--out", str(out), "--no-progress"])
    assert f"{n} runs: {n} complete (skipped), 0 to run" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in runs.iterdir()} == before
    gone = _name("random", "plain", "none", 0, BUDGET)
    (runs / f"{gone}.json").unlink()  # an interrupted run
    stale = runs / f"{_name('esmc', 'plain', 'paper', 1, BUDGET)}.json"
    record = json.loads(stale.read_text())
    record["code"]["esmc_agent"]["sha256"] = "0" * 16  # made by other code
    stale.write_text(json.dumps(record))
    compare.main(["--quick", "--out", str(out), "--no-progress"])
    assert f"{n - 2} complete (skipped), 2 to run" in capsys.readouterr().out
    after = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    changed = {k for k in after if after[k] != before.get(k)}
    assert {k.split(".")[0] for k in changed} == {gone, stale.stem}


def test_models_optional_resumes_records_without_their_zips(quick_run, tmp_path, capsys):
    """Records committed without their model zips: with ``--models-optional`` a resume skips them and its
    report counts them; ``--evaluate`` names them apart from incomplete runs; without the flag they rerun
    (``tests/test_bench_sweep.py`` checks that at the sweep's level)."""
    import shutil

    out = tmp_path / "committed"
    shutil.copytree(quick_run[0], out)
    n = len(GROUPS) * QUICK["seeds"] + 4 * QUICK["seeds"]
    zips = list((out / "runs").glob("*.zip"))
    bare = {p.name.split(".")[0] for p in zips}
    assert zips and 0 < len(bare) < n  # the random runs have no model
    for p in zips:
        p.unlink()
    capsys.readouterr()
    summary = compare.main(["--quick", "--out", str(out), "--no-progress", "--models-optional"])
    printed = capsys.readouterr().out
    assert f"{n} runs: {n} complete (skipped; {len(bare)} of them without their optional files), 0 to run" in printed
    assert summary["runs"] == n and "not complete" not in printed
    res = compare.main(["--evaluate", str(out), "--no-progress"])
    assert sorted(res["without_models"]) == sorted(bare) and res["missing"] == []
    assert "without their model zips (not evaluated)" in capsys.readouterr().out


def test_replot_reuses_the_stored_settings_and_changes_no_number(quick_run, capsys):
    out, _ = quick_run
    before = json.loads((out / "summary.json").read_text())
    (out / "curves.png").unlink()
    after = compare.main(["--replot", "--out", str(out)])  # no --quick: the settings come from sweep.json
    assert "to run" not in capsys.readouterr().out
    assert (out / "curves.png").exists()
    for key in ("groups", "comparisons", "checkpoints", "window", "threshold"):
        assert json.loads(json.dumps(after[key])) == before[key], key
    with pytest.raises(SystemExit):
        compare.main(["--replot", "--out", str(out), "--window", "40"])
    assert "never changes a number" in capsys.readouterr().err


def test_parallel_jobs_match_inline_and_saved_models_evaluate_again(tmp_path, capsys):
    argv = ["--agents", "esmc", "mfec", "random", "dqn", "--hp-sets", "default", "--inputs", "plain"] + SMALL + ["--seeds", "1"]
    compare.main(argv + ["--out", str(tmp_path / "inline")])
    compare.main(argv + ["--out", str(tmp_path / "jobs"), "--jobs", "2"])  # spawn-context process pool
    inline = sorted((tmp_path / "inline" / "runs").glob("*.csv"))
    assert len(inline) == 5  # 4 agents, and DQN's run of the checkpoint's budget
    for path in inline:
        assert path.read_text() == (tmp_path / "jobs" / "runs" / path.name).read_text(), path.name  # seeded
        a = json.loads(path.with_suffix(".json").read_text())["eval"]
        b = json.loads((tmp_path / "jobs" / "runs" / path.with_suffix(".json").name).read_text())["eval"]
        assert a == b
    res = compare.main(["--evaluate", str(tmp_path / "jobs")])
    assert res["differ"] == [] and res["missing"] == [] and res["matches_stored"] == 2 + 2 + 2 + 2 + 1  # checkpoints
    assert (tmp_path / "jobs" / "evaluation-2x8.json").exists()
    for option in ("--eval-episodes", "--eval-steps"):
        with pytest.raises(SystemExit):
            compare.parse_args(["--evaluate", str(tmp_path / "jobs"), option, "0"])
        assert f"{option} must be at least 1" in capsys.readouterr().err
    more = compare.main(["--evaluate", str(tmp_path / "jobs"), "--eval-episodes", "3"])
    assert more["episodes"] == 3 and more["matches_stored"] == 0
    ev = more["evaluations"][_name("esmc", "plain", "paper", 0, 64)]["64"]
    assert ev["deterministic"]["episodes"] == 3 and ev["seeds"] == [1_000_000, 1_000_001, 1_000_002]


@pytest.mark.parametrize("agent, inp, hp", [("ppo", "stack", "zoo"), ("dqn", "plain", "default")])
def test_sb3_runs_are_reproducible(tmp_path, agent, inp, hp):
    run = compare.CompareRun("RobotinoBox-v0", agent, inp, hp, seed=3, steps=272, bin=16, eval_at=(136, 272),
                             eval_episodes=1, eval_steps=8, history=3)
    a = compare.run_one(run, tmp_path / "a")
    b = compare.run_one(run, tmp_path / "b")
    name = f"{run.name}.csv"
    assert (tmp_path / "a" / "runs" / name).read_text() == (tmp_path / "b" / "runs" / name).read_text()
    assert a["eval"] == b["eval"]


def test_hyperparameter_file_env_kwargs_and_env_version(tmp_path):
    text = (ROOT / "benchmarks" / "hyperparams" / "ppo.yml").read_text().replace("n_steps: 2048", "n_steps: 16").replace("batch_size: 64", "batch_size: 16")
    mine = tmp_path / "mine.yml"
    mine.write_text(text)
    argv = ["--agents", "ppo", "random", "--hp-sets", "default", "--inputs", "plain", "--seeds", "1", "--steps", "32",
            "--bin", "16", "--window", "16", "--checkpoints", "16", "--eval-episodes", "1", "--eval-steps", "4",
            "--bootstrap-reps", "100", "--no-progress", "--no-fitted"]
    out = tmp_path / "out"
    compare.main(argv + ["--hyperparams", f"ppo={mine}", "--env", "RobotinoBox-v0", "--env-kwargs",
                         '{"arena_size": [3.0, 1.8]}', "--out", str(out)])
    (ppo,) = (out / "runs").glob("RobotinoBox-v0-*__ppo__*.json")
    record = json.loads(ppo.read_text())
    assert record["config"]["agent_params"]["n_steps"] == 16
    assert record["config"]["env_kwargs"] == {"arena_size": [3.0, 1.8]} and record["config"]["env_id"] == "RobotinoBox-v0"
    summary = json.loads((out / "summary.json").read_text())
    ppo_group = next(g for g in summary["groups"] if g["agent"] == "ppo")
    assert ppo_group["checkpoints"]["16"]["source"] == "schedule-bound"  # --no-fitted


def test_bad_arguments(capsys):
    for argv, says in [(["--agents", "sac"], "unknown agent"),
                       (["--steps", "150", "--bin", "100"], "multiple of --bin"),
                       (["--hyperparams", "zoo"], "--hp-sets"),
                       (["--hyperparams", "/no/such/ppo.yml"], "no such file"),
                       (["--hyperparams", "x.yml"], "ppo=FILE"),
                       (["--env-kwargs", "{bad"], "not JSON"),
                       (["--env-kwargs", '{"arena_sise": [1, 1]}'], "does not make"),
                       (["--address", "auto"], "--backend ray"),
                       (["--threshold", "1.5"], "between 0 and 1"),
                       (["--env", "RobotinoBox-v9"], "not a registered Gymnasium env"),
                       (["--quick", "--steps", "100"], "multiples of ppo's n_envs = 8"),
                       (["--checkpoints", "0"], "--checkpoints are env steps and must be at least 1"),
                       (["--checkpoints", "1200", "-5"], "must be at least 1, got 1200 -5")]:
        with pytest.raises(SystemExit):
            compare.parse_args(argv)
        assert says in capsys.readouterr().err, argv
    args = compare.parse_args(["--quick", "--seeds", "3", "--agents", "esmc,ppo"])
    assert args.seeds == 3 and args.steps == QUICK["steps"] and args.agents == ("esmc", "ppo")
    assert compare.CompareArgs().seeds == 10  # the default full run


@pytest.mark.parametrize("algo, params, budget, checkpoints", [
    ("ppo", {"n_steps": 16, "batch_size": 16, "n_epochs": 2}, 64, (16, 17, 40, 64)),
    ("dqn", {"learning_starts": 10, "train_freq": 4, "gradient_steps": 1, "buffer_size": 1000}, 40, (12, 13, 40)),
])
def test_update_counts_of_the_tables_match_sb3(algo, params, budget, checkpoints):
    """The checkpoint tables say how often an SB3 learner had trained by the checkpoint (0: not yet);
    the count from the hyperparameters equals SB3's own counter in the model saved there."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    from benchmarks.baselines import StepMetrics, load_hyperparams, make_sb3, online_metrics_callback
    from benchmarks.compare.analysis import sb3_updates

    full = {**load_hyperparams(algo, "default"), **params}
    model, _ = make_sb3(algo, full, "RobotinoBox-v1", "plain", seed=0)
    metrics, seen = StepMetrics(budget), {}
    per_train = full["n_epochs"] if algo == "ppo" else full["gradient_steps"]  # SB3's _n_updates per training

    class Watch(BaseCallback):
        def _on_step(self) -> bool:
            if metrics.n in checkpoints:
                seen[metrics.n] = self.model._n_updates // per_train
            return True

    model.learn(budget, callback=CallbackList([online_metrics_callback(metrics), Watch()]))
    assert seen == {c: sb3_updates(algo, full, c) for c in checkpoints}
    assert sb3_updates(algo, full, checkpoints[0]) == 0
    assert sb3_updates("esmc", {}, 100) is None


@pytest.mark.parametrize("name", ["compare-v1", "compare-v1-rerun", "compare-v2"])
def test_published_data_is_complete(name):
    """``--replot --out assets/data/NAME`` needs every run's record and curve in the
    repository (without the model zips): as many records as the summary counts, each with its CSV,
    every seed of every row there."""
    folder = Path(__file__).resolve().parents[1] / "assets" / "data" / name
    summary = json.loads((folder / "summary.json").read_text())
    records = [json.loads(p.read_text()) for p in sorted((folder / "runs").glob("*.json"))]
    assert len(records) == summary["runs"] > 0
    for rec in records:
        assert rec["complete"] and (folder / "runs" / rec["files"]["csv"]).is_file(), rec["name"]
    seeds = {s for g in summary["groups"] for s in g["seeds"]}
    for g in summary["groups"]:
        assert set(g["seeds"]) == seeds, (g["agent"], g["input"], g["hyperparams"])
    assert not list((folder / "runs").glob("*.zip"))


#: The published tables: the page, its markers and the folder whose committed records make it. The README
#: shows v2's (docs/comparison.md includes it); docs/comparison.md holds v1's.
PUBLISHED_TABLES = {
    "v2": (ROOT / "README.md", "v2-results", ROOT / "assets" / "data" / "compare-v2", "RobotinoBox-v2"),
    "v1": (ROOT / "docs" / "comparison.md", "v1-results", ROOT / "assets" / "data" / "compare-v1-rerun", "RobotinoBox-v1"),
}


@pytest.mark.parametrize("version", list(PUBLISHED_TABLES))
def test_a_published_table_comes_from_the_committed_records(version):
    """The page, between ``<!-- vN-results -->`` and ``<!-- /vN-results -->``: its table is ``short_table`` of
    the committed summary, every row, and nothing else; the summary is what the committed records give again (every IQM and per-seed
    value at every checkpoint, frozen evaluations included, and every learning-speed count and censored
    median; the bootstrap intervals are not recomputed here), from one code version, all 10 seeds, on
    the env the table names."""
    page, marker, folder, env_id = PUBLISHED_TABLES[version]
    from dataclasses import replace

    from benchmarks.compare.analysis import summarise
    from benchmarks.compare.cli import load_records
    from benchmarks.compare.report import short_table
    from benchmarks.compare.runs import run_specs

    summary = json.loads((folder / "summary.json").read_text())
    text = page.read_text()
    assert text.count(f"<!-- {marker} -->") == 1, (page, marker)
    block = text.split(f"<!-- {marker} -->\n", 1)[1].split(f"<!-- /{marker} -->", 1)[0]
    rows = [line for line in block.splitlines() if line.startswith("|")]
    assert rows == short_table(summary).splitlines()
    assert len(summary["code"]) == 1 and summary["runs_other_code"] == 0
    assert json.loads((folder / "sweep.json").read_text())["settings"]["env_id"] == env_id

    args = compare.parse_args(["--replot", "--out", str(folder)])
    specs = run_specs(args, must_exist=False)
    records = load_records(specs, folder, data_only=True)
    assert len(records) == len(specs) == summary["runs"] == 290
    again = summarise(records, replace(args, bootstrap_reps=200))
    assert [(g["agent"], g["input"], g["hyperparams"], g["seeds"]) for g in again["groups"]] == \
        [(g["agent"], g["input"], g["hyperparams"], g["seeds"]) for g in summary["groups"]]
    assert all(g["seeds"] == list(range(10)) for g in summary["groups"])

    def values(e):
        return round(e["iqm"], 12), [round(v, 12) for v in e["per_seed"]]

    for mine, theirs in zip(again["groups"], summary["groups"]):
        for c, cp in theirs["checkpoints"].items():
            for kind in ("trailing", "auc"):
                for metric, e in cp[kind].items():
                    assert values(mine["checkpoints"][c][kind][metric]) == values(e), (mine["agent"], c, kind, metric)
            for mode, ev in cp["eval"].items():
                for metric in ("collision_rate", "utility"):
                    assert values(mine["checkpoints"][c]["eval"][mode][metric]) == values(ev[metric])
        for h, sp in theirs["speed"].items():
            assert mine["speed"][h]["source"] == sp["source"]
            for which in ("first_crossing", "sustained"):
                got, want = mine["speed"][h][which], sp[which]
                assert (got["reached"], got["median"]) == (want["reached"], want["median"]), (mine["agent"], h, which)


def test_published_v1_records_of_fingerprint_version_1_still_replot(capsys):
    """The migration: records made before the fingerprint saw the model and the libraries (their ``code``
    holds the two packages only) load for ``--replot``, each counted as made by other code (a rerun would
    run it again)."""
    from benchmarks.compare.cli import load_records
    from benchmarks.compare.runs import run_specs

    folder = ROOT / "assets" / "data" / "compare-v1"
    args = compare.parse_args(["--replot", "--out", str(folder)])
    specs = run_specs(args, must_exist=False)
    records = load_records(specs, folder, data_only=True)
    assert len(records) == len(specs) == json.loads((folder / "summary.json").read_text())["runs"]
    assert all(set(r["code"]) == {"esmc_agent", "robotino_env"} for r in records.values())
    assert f"{len(records)} of {len(records)} differ" in capsys.readouterr().out
    run = specs[0]
    assert sweep.load_record(run, folder) is None and not sweep.same_code(records[run], run=run)


def test_runs_of_one_code_from_two_checkouts_count_as_one_version(quick_run, tmp_path):
    """A record names its code by path and hash; runs made in two clones of the same commit (other
    paths, same hashes) are one code version in the summary and not "made by other code"."""
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(quick_run[0], out)
    path = next((out / "runs").glob("*.json"))
    record = json.loads(path.read_text())
    for entry in record["code"].values():
        entry["path"] = "/elsewhere/" + Path(entry["path"]).name
    path.write_text(json.dumps(record))
    summary = compare.main(["--replot", "--out", str(out)])
    assert len(summary["code"]) == 1
    assert "made by other code" not in (out / "results.md").read_text()


def test_the_fingerprint_of_a_comparison_run_names_its_scene_and_its_learners_libraries(tmp_path):
    import shutil

    from robotino_env.assets_path import asset_path

    shutil.copytree(asset_path("robotino"), tmp_path / "model")
    mine = str(tmp_path / "model" / "scene.xml")
    kw = json.dumps({"xml_file": mine})
    esmc = compare.CompareRun("RobotinoBox-v1", "esmc", "plain", "paper", 0, 64, 16, (64,), 1, 8, 3, kw)
    ppo = compare.CompareRun("RobotinoBox-v1", "ppo", "plain", "zoo", 0, 64, 16, (64,), 1, 8, 3)
    a, b = sweep.code_fingerprint(esmc), sweep.code_fingerprint(ppo)
    assert a["model"]["path"] == mine and b["model"]["path"].endswith("assets/robotino/scene.xml")
    assert a["model"]["sha256"] == b["model"]["sha256"]  # the same bytes in both scenes
    assert set(a["libraries"]["versions"]) == {"mujoco", "numpy", "gymnasium"}
    assert set(b["libraries"]["versions"]) == {"mujoco", "numpy", "gymnasium", "stable-baselines3", "torch"}
    assert a["esmc_agent"] == b["esmc_agent"] and a["robotino_env"] == b["robotino_env"]


def test_replot_warns_where_a_record_was_made_with_other_model_files(quick_run, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(quick_run[0], out)
    path = out / "runs" / f"{_name('random', 'plain', 'none', 0, BUDGET)}.json"
    record = json.loads(path.read_text())
    record["code"]["model"]["sha256"] = "0" * 16
    path.write_text(json.dumps(record))
    compare.main(["--replot", "--out", str(out)])
    said = capsys.readouterr().out
    assert "WARNING: the runs were made by 2 version(s)" in said and "1 of 26 differ" in said
    assert "1 of the" in (out / "results.md").read_text()


def _fake_record(run, collision):
    """A complete record of ``run`` whose per-bin collision curve is ``collision`` (current and utility flat)."""
    collision = np.asarray(collision, float)
    n = run.steps // run.bin
    assert collision.size == n
    ev = {m: {"utility": -0.2, "collision_rate": 0.0, "motor_current": 0.2, "episode_return": -1.0, "episodes": 1,
              "steps": 8} for m in EVAL_MODES}
    return {"complete": True, "config": run.config(), "code": sweep.code_fingerprint(run), "n_envs": 1,
            "eval": {str(c): {**ev, "seeds": [0]} for c in run.eval_at}, "versions": {},
            "wall_time_s": {"warmup": 0.0, "learn": 1.0, "eval": 0.0, "total": 1.0}, "learn_steps_per_s": 1.0,
            "curve": {"step": (np.arange(n) + 1.0) * run.bin, "collision_rate": collision,
                      "motor_current": np.full(n, 0.2), "utility": -collision}}


def test_learning_speed_comes_from_runs_whose_schedule_fits_the_horizon():
    """Budget 100 steps, bins of 10, window 20, checkpoint 60 (more than one window: a speed horizon).
    Per-bin collision rates, by hand (trailing 2-bin means, full windows from bin 2 on):

    - DQN's long run (100): 1 1 1 1 1 1 1 0 0 0 -> windows below 0.05 from step 90 on;
      its fitted run (60): 1 1 0 0 0 0 -> from step 40 on;
    - the eSMC (100): 1 0 0 0 0 0 1 1 0 0 -> first at 30; within 60 it stays from 30 on, within 100 the
      windows at 70, 80 and 90 (0.5, 1.0, 0.5) are above, so it stays only from 100 on.
    Within 60 every row's values come from runs whose schedule fits 60 (DQN's fitted run, the eSMC's long
    run cut at 60); within 100, DQN's are schedule-bound."""
    from benchmarks.compare.analysis import summarise

    args = compare.parse_args(["--agents", "esmc", "dqn", "--hp-sets", "default", "--inputs", "plain", "--steps", "100",
                               "--bin", "10", "--window", "20", "--checkpoints", "60", "--seeds", "3",
                               "--bootstrap-reps", "200", "--no-progress"])
    specs = compare.run_specs(args)
    assert sorted((r.agent, r.steps) for r in specs if r.seed == 0) == [("dqn", 60), ("dqn", 100), ("esmc", 100)]
    curves = {("dqn", 100): [1, 1, 1, 1, 1, 1, 1, 0, 0, 0], ("dqn", 60): [1, 1, 0, 0, 0, 0],
              ("esmc", 100): [1, 0, 0, 0, 0, 0, 1, 1, 0, 0]}
    records = {r: _fake_record(r, curves[(r.agent, r.steps)]) for r in specs}
    s = summarise(records, args)
    assert s["speed_horizons"] == [60, 100]
    dqn, esmc = (next(g for g in s["groups"] if g["agent"] == a) for a in ("dqn", "esmc"))
    assert dqn["speed"]["60"]["source"] == "fitted" and dqn["speed"]["100"]["source"] == "schedule-bound"
    assert esmc["speed"]["60"]["source"] == "schedule-free" and esmc["speed"]["100"]["source"] == "budget"
    assert dqn["speed"]["60"]["target_updates"] == 0 and esmc["speed"]["60"]["target_updates"] is None
    for g, h, first, sustained in [(dqn, "60", 40, 40), (dqn, "100", 90, 90), (esmc, "60", 30, 30),
                                   (esmc, "100", 30, 100)]:
        sp = g["speed"][h]
        assert sp["first_crossing"]["median"] == first and sp["sustained"]["median"] == sustained, (g["agent"], h)
        assert sp["sustained"]["reached"] == 3 and sp["sustained"]["horizon"] == int(h)
    assert dqn["sustained"] == dqn["speed"]["100"]["sustained"]  # the budget's, as before
    # the fitted curves: DQN's from its run of budget 60, the eSMC's long run cut at 60
    assert dqn["curves_fitted"]["60"]["collision_rate"]["iqm"][-1] == 0.0
    assert esmc["curves_fitted"]["60"]["step"] == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
    from benchmarks.compare.report import results_markdown, short_table

    md = results_markdown(s)
    assert "| dqn | plain | default | fitted, 0 updates, 0 target updates | 3/3, median 40 [40, 40] |" in md
    assert "3/3, 90 (schedule-bound)" in short_table(s)


def test_a_folder_of_another_env_is_refused_with_the_setting_to_give(tmp_path):
    """The default env is RobotinoBox-v2; going on in a folder of v1 runs without --env is refused before
    any run starts, and the message names the stored env, so the user can give it."""
    assert compare.parse_args([]).env_id == "RobotinoBox-v2"
    out = tmp_path / "v1"
    out.mkdir()
    settings = {"settings": {"env_id": "RobotinoBox-v1", "window": 1200, "threshold": 0.05, "bin": 100}}
    (out / "sweep.json").write_text(json.dumps(settings))
    with pytest.raises(SystemExit, match="--env RobotinoBox-v1 there, RobotinoBox-v2 now"):
        compare.main(["--out", str(out), "--agents", "random", "--seeds", "1", "--steps", "200", "--no-fitted",
                      "--checkpoints", "100", "--no-progress"])
    assert not (out / "runs").exists()


def test_the_readmes_words_on_the_v2_table_are_its_records():
    """The README's sentences under the v2 table quote the committed summaries (v2's and v1's): each
    number, formatted as the page shows it, is in the page."""
    def group(summary, agent, inp="plain", hp="paper"):
        return next(g for g in summary["groups"] if (g["agent"], g["input"], g["hyperparams"]) == (agent, inp, hp))

    def iqm(g, c, kind, metric, f=".3f", interval=False):
        e = g["checkpoints"][c][kind][metric]
        return f"{e['iqm']:{f}}" + (f" [{e['low']:{f}}, {e['high']:{f}}]" if interval else "")

    v2 = json.loads((ROOT / "assets" / "data" / "compare-v2" / "summary.json").read_text())
    v1 = json.loads((ROOT / "assets" / "data" / "compare-v1-rerun" / "summary.json").read_text())
    text = " ".join((ROOT / "README.md").read_text().split())
    esmc, eucl = group(v2, "esmc"), group(v2, "esmc-euclidean")
    sustained = [g["speed"]["9600"]["sustained"]["reached"] for g in (esmc, eucl)]
    assert f"on {sustained[0]} and {sustained[1]} of 10 seeds" in text
    others = [g for g in v2["groups"] if g["agent"] in ("ppo", "dqn", "mfec")]
    assert all(g["speed"]["9600"]["sustained"]["reached"] == 10 for g in others)
    assert f"collide {iqm(esmc, '50000', 'trailing', 'collision_rate')}-{iqm(eucl, '50000', 'trailing', 'collision_rate')}" in text
    base = sorted(float(iqm(g, "50000", "trailing", "collision_rate")) for g in others if g["agent"] != "mfec")
    assert f"the baselines {base[0]:.3f}-{base[-1]:.3f}" in text
    best = max(v2["groups"], key=lambda g: g["checkpoints"]["50000"]["trailing"]["utility"]["iqm"])
    assert (best["agent"], best["input"]) == ("ppo", "stack")
    assert (f"({iqm(best, '50000', 'trailing', 'utility')} against the eSMC's "
            f"{iqm(esmc, '50000', 'trailing', 'utility')} / {iqm(eucl, '50000', 'trailing', 'utility')})") in text
    assert f"the eSMC ({iqm(esmc, '1200', 'trailing', 'collision_rate', interval=True)}, correlation)" in text
    assert f"PPO-zoo on the stack is at {iqm(group(v2, 'ppo', 'stack', 'zoo'), '1200', 'trailing', 'collision_rate', interval=True)}" in text
    assert f"the random policy at {iqm(group(v2, 'random', hp='none'), '1200', 'trailing', 'collision_rate')}" in text
    v1_early = sorted(iqm(group(v1, a), "1200", "trailing", "collision_rate") for a in ("esmc", "esmc-euclidean"))
    assert f"({v1_early[0]}-{v1_early[1]} against random's {iqm(group(v1, 'random', hp='none'), '1200', 'trailing', 'collision_rate')})" in text
    assert f"The eSMC draws {iqm(esmc, '50000', 'trailing', 'motor_current', '.2f')} A at 50,000 steps, " \
           f"{iqm(group(v1, 'esmc'), '50000', 'trailing', 'motor_current', '.2f')} A on v1" in text
    assert f"the eSMC's is {iqm(esmc, '50000', 'trailing', 'utility')} (v1 {iqm(group(v1, 'esmc'), '50000', 'trailing', 'utility')})" in text
    rnd = [iqm(group(s, "random", hp="none"), "50000", "trailing", "utility") for s in (v2, v1)]
    assert f"the random policy's {rnd[0]} (v1 {rnd[1]})" in text
