"""benchmarks.speed env with a tiny budget: its rows, their arithmetic and its options (no wall-time asserts)."""

import json

import pytest

from benchmarks import speed


def test_env_speed_rows_and_their_arithmetic(tmp_path):
    speed.main(["env", "--epochs", "20", "--rounds", "1", "--drives", "v1", "--timesteps", "0.005", "0.01",
                "--out", str(tmp_path)])
    result = json.loads((tmp_path / "env.json").read_text())
    assert result["config"]["epochs"] == 20 and result["config"]["drives"] == ["v1"]
    rows = result["results"]
    assert [(r["env"], r["timestep"]) for r in rows] == [("RobotinoBox-v1", 0.005), ("RobotinoBox-v1", 0.01)]
    for r in rows:
        assert r["physics_steps_per_epoch"] == round(0.5 / r["timestep"])  # 0.5 s epochs
        assert r["real_time_factor"] == pytest.approx(r["env_epochs_per_s"] * 0.5)
        # the ratios are bare time over env time, i.e. env throughput over bare throughput
        assert r["ratio_to_mj_step"] == pytest.approx(r["env_epochs_per_s"] / r["bare_mj_step_epochs_per_s"])
        assert r["ratio_to_rollout"] == pytest.approx(r["env_epochs_per_s"] / r["bare_rollout_epochs_per_s"])
        assert r["physics_steps_per_s_in_env"] == pytest.approx(r["env_epochs_per_s"] * r["physics_steps_per_epoch"])


@pytest.mark.parametrize("argv", [["env", "--epochs", "0"], ["env", "--rounds", "-1"], ["env", "--drives", "v5"]])
def test_env_speed_refuses_bad_options(argv):
    with pytest.raises(SystemExit):
        speed.main(argv)
