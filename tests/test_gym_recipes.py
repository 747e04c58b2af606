"""benchmarks.gym_recipes runs end to end with a tiny budget (--quick), in a subprocess as a user would."""

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_gym_recipes_quick_writes_its_table(tmp_path):
    out = tmp_path / "recipes"
    r = subprocess.run([sys.executable, "-m", "benchmarks.gym_recipes", "--quick", "--envs", "CartPole-v1",
                        "MountainCar-v0", "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "| CartPole-v1 | longer | esmc | 1 |" in r.stdout and "| MountainCar-v0 | shorter | random | 1 |" in r.stdout
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(row["env"], row["policy"]) for row in rows] == [
        (env, policy) for env in ("CartPole-v1", "MountainCar-v0") for policy in ("esmc", "random", "oracle T=2")]
    cartpole = rows[0]
    assert int(cartpole["episodes"]) > 5 and 8 <= float(cartpole["mean_length"]) <= 300
    assert (out / "summary.md").read_text() in r.stdout and (out / "versions.json").exists()
