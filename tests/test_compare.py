"""python -m benchmarks.compare: the --quick smoke run end to end, resume, replot, parallel jobs, seeding."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import compare

ROOT = Path(__file__).resolve().parents[1]
EXPECTED_ROWS = [("esmc", "plain", "paper"), ("esmc-euclidean", "plain", "paper"), ("esmc-exact", "plain", "paper")] + [
    (algo, inp, hp) for algo in ("ppo", "dqn") for hp in ("zoo", "default") for inp in ("plain", "stack")
] + [("random", "plain", "none")]
QUICK = compare.QUICK


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "quick"
    proc = subprocess.run([sys.executable, "-m", "benchmarks.compare", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, proc.stdout


def test_quick_writes_table_figure_runs_and_versions(quick_run):
    out, stdout = quick_run
    md = (out / "results.md").read_text()
    for agent, inp, hp in EXPECTED_ROWS:
        assert md.count(f"| {agent} | {inp} | {hp} |") == 2, (agent, inp, hp)  # both tables
        assert any(line.split()[:3] == [agent, inp, hp] for line in stdout.splitlines())  # printed table
    assert f"collision @{QUICK['steps']}" in md and "[" in md
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    versions = json.loads((out / "versions.json").read_text())
    assert {"python", "mujoco", "gymnasium", "stable-baselines3", "torch"} <= set(versions)

    csvs = sorted((out / "runs").glob("*.csv"))
    assert len(csvs) == len(EXPECTED_ROWS) * QUICK["seeds"]
    name = "RobotinoBox-v1__ppo__stack__zoo__seed1"
    assert (out / "runs" / f"{name}.csv").exists() and (out / "runs" / f"{name}.json").exists()
    for path in csvs:
        with open(path) as f:
            rows = list(csv.reader(f))
        assert rows[0] == ["step", "collision_rate", "motor_current", "utility"]
        data = np.array(rows[1:], float)
        n_bins = QUICK["steps"] // QUICK["bin"]
        np.testing.assert_array_equal(data[:, 0], np.arange(1, n_bins + 1) * QUICK["bin"])
        assert np.all((data[:, 1] >= 0) & (data[:, 1] <= 1))
        assert np.all((data[:, 2] >= 0) & (data[:, 2] <= 2))
        assert np.all((data[:, 3] >= -3.8) & (data[:, 3] <= 0))
        record = json.loads(path.with_suffix(".json").read_text())
        assert record["complete"] and record["eval"]["steps"] == QUICK["eval_steps"] * QUICK["eval_episodes"]
        assert record["extra"].get("sb3_num_timesteps", QUICK["steps"]) == QUICK["steps"]  # budget exact
    ppo_zoo = json.loads((out / "runs" / f"{name}.json").read_text())
    assert ppo_zoo["n_envs"] == 8 and ppo_zoo["config"]["agent_params"]["n_steps"] == 32

    summary = json.loads((out / "summary.json").read_text())
    assert summary["checkpoints"] == [QUICK["steps"]]  # 1,200 and 9,600 clipped to the budget
    for g in summary["groups"]:
        e = g["checkpoints"][str(QUICK["steps"])]["collision_rate"]
        assert e["low"] <= e["iqm"] <= e["high"]
        assert g["steps_to_threshold"]["runs"] == QUICK["seeds"]


def test_rerun_skips_complete_runs_and_redoes_a_missing_one(quick_run, capsys):
    out, _ = quick_run
    runs = out / "runs"
    before = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    compare.main(["--quick", "--out", str(out)])
    n = len(EXPECTED_ROWS) * QUICK["seeds"]
    assert f"{n} complete (skipped), 0 to run" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in runs.iterdir()} == before
    (runs / "RobotinoBox-v1__random__plain__none__seed0.json").unlink()  # an interrupted run
    compare.main(["--quick", "--out", str(out)])
    assert f"{n - 1} complete (skipped), 1 to run" in capsys.readouterr().out
    after = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    changed = {k for k in after if after[k] != before.get(k)}
    assert changed == {"RobotinoBox-v1__random__plain__none__seed0.json", "RobotinoBox-v1__random__plain__none__seed0.csv"}


def test_replot_from_saved_data(quick_run, capsys):
    out, _ = quick_run
    png = out / "curves.png"
    png.unlink()
    summary = compare.main(["--replot", "--out", str(out), "--threshold", "0.5"])
    assert "to run" not in capsys.readouterr().out  # nothing was run
    assert png.exists() and summary["threshold"] == 0.5
    assert "collision rate <= 0.5" in (out / "results.md").read_text()
    # a threshold above every run's collision rate is reached at the first full window
    assert all(g["steps_to_threshold"]["reached"] == len(g["seeds"]) for g in summary["groups"]
               if max(g["checkpoints"][str(QUICK["steps"])]["collision_rate"]["per_seed"]) < 0.4)


def test_parallel_jobs_match_the_inline_runs(tmp_path):
    argv = ["--agents", "esmc", "random", "--steps", "64", "--bin", "16", "--window", "32", "--seeds", "2",
            "--eval-steps", "16", "--bootstrap-reps", "200"]
    compare.main(argv + ["--out", str(tmp_path / "inline")])
    compare.main(argv + ["--out", str(tmp_path / "jobs"), "--jobs", "2"])  # spawn-context process pool
    inline = sorted((tmp_path / "inline" / "runs").glob("*.csv"))
    assert len(inline) == 4
    for path in inline:
        assert path.read_text() == (tmp_path / "jobs" / "runs" / path.name).read_text(), path.name  # seeded
    job = json.loads((tmp_path / "jobs" / "runs" / "RobotinoBox-v1__esmc__plain__paper__seed1.json").read_text())
    assert job["jobs"] == 2


@pytest.mark.parametrize("agent, inp, hp", [("ppo", "stack", "zoo"), ("dqn", "plain", "default")])
def test_sb3_runs_are_reproducible(tmp_path, agent, inp, hp):
    spec = compare.RunSpec("RobotinoBox-v0", agent, inp, hp, seed=3, steps=272, bin=16, eval_episodes=1,
                           eval_steps=8, eval_deterministic=True, history=3)
    a = compare.run_one(spec, str(tmp_path / "a"))
    b = compare.run_one(spec, str(tmp_path / "b"))
    name = f"{spec.name}.csv"
    assert (tmp_path / "a" / "runs" / name).read_text() == (tmp_path / "b" / "runs" / name).read_text()
    assert a["eval"]["utility"] == b["eval"]["utility"]


def test_bad_arguments():
    with pytest.raises(SystemExit):
        compare.parse_args(["--agents", "sac"])
    with pytest.raises(SystemExit):
        compare.parse_args(["--steps", "150", "--bin", "100"])
    args = compare.parse_args(["--quick", "--seeds", "3", "--agents", "esmc,ppo"])
    assert args.seeds == 3 and args.steps == QUICK["steps"] and args.agents == ("esmc", "ppo")


def test_env_option_picks_the_version_and_refuses_unknown_ids(tmp_path, capsys):
    argv = ["--agents", "random", "--steps", "32", "--bin", "16", "--window", "16", "--seeds", "1",
            "--eval-steps", "8", "--bootstrap-reps", "200"]
    compare.main(argv + ["--env", "RobotinoBox-v0", "--out", str(tmp_path)])
    assert (tmp_path / "runs" / "RobotinoBox-v0__random__plain__none__seed0.csv").exists()
    with pytest.raises(SystemExit):
        compare.main(argv + ["--env", "RobotinoBox-v9", "--out", str(tmp_path)])
    assert "not a registered Gymnasium env" in capsys.readouterr().err
