"""The MJCF assets travel inside the wheel: a non-editable install finds them."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(d), str(ROOT)],
        check=True,
    )
    (path,) = d.glob("robotino_esmc-*.whl")
    return path


def test_wheel_contains_assets_and_env_runs_from_it(tmp_path, wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "robotino_env/assets/robotino/scene.xml" in names
    assert "robotino_env/assets/robotino/robotino.xml" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import robotino_env, robotino_env.assets_path as a; "
        "p = a.asset_path('robotino', 'scene.xml'); "
        f"assert str(p).startswith({str(site)!r}), p; "
        "env = robotino_env.RobotinoBoxEnv(); env.reset(seed=0); env.step(0); print('ok')"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_wheel_carries_the_agent_and_the_benchmarks_which_run_from_any_directory(tmp_path, wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("esmc_agent/compiled/__init__.py", "esmc_agent/reference.py", "benchmarks/sweep/__init__.py",
              "benchmarks/sweep/runners.py", "benchmarks/identify/__main__.py", "robotino_env/box/physics.py",
              "robotino_env/twin/server.py", "robotino_env/real_safety.py", "esmc_agent/validation.py",
              "benchmarks/compare/cli.py", "benchmarks/paper/cli.py", "benchmarks/hyperparams/ppo.yml",
              "benchmarks/hyperparams/dqn.yml"):
        assert f in names, f
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    argv = [sys.executable, "-m", "benchmarks.compare", "--agents", "random", "ppo", "--hp-sets", "default",
            "--inputs", "plain", "--steps", "32", "--bin", "16", "--window", "16", "--no-fitted", "--seeds", "1",
            "--eval-episodes", "1", "--eval-steps", "8", "--bootstrap-reps", "100", "--out", "out"]
    run = subprocess.run(argv, cwd=elsewhere, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert (elsewhere / "out" / "results.md").exists()
    record = (elsewhere / "out" / "runs" / "RobotinoBox-v2__ppo__plain__default__seed0__32.json").read_text()
    assert str(site / "esmc_agent") in record  # the code hash names the wheel's code, not the checkout's
