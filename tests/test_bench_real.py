"""benchmarks.real: per-epoch rows as they happen, checkpoints, and a resume after a crash (lockstep twin)."""

from __future__ import annotations

import csv
import io
import json

import pytest

from benchmarks.real import run
from robotino_env.twin import start_twin


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_interrupted_run_resumes_from_its_checkpoint(tmp_path):
    from esmc_agent import ESMCAgent

    server = start_twin(clock="lockstep", seed=0)
    try:
        cfg = {"host": "127.0.0.1", "port": server.port, "time_scale": 1.0, "currents": "sim", "api2_library": None,
               "sim": False, "minutes": 0.25, "metric": "correlation", "seed": 0, "checkpoint_every": 10}  # fmt: skip
        out = tmp_path / "run"
        lines = io.StringIO()
        assert run(cfg, out, stop_after=25, progress_every=10, stream=lines) == {"stopped": True, "epochs": 25}
        assert [int(r["epoch"]) for r in _rows(out / "epochs.csv")] == list(range(25))  # every epoch as it happened
        assert json.loads((out / "checkpoint.json").read_text())["epochs"] == 20
        assert "min | epoch 10 | collisions" in lines.getvalue() and "battery 24.0 V" in lines.getvalue()
        with pytest.raises(FileExistsError, match="--resume"):
            run(cfg, out)
        assert run(cfg, out, resume=True, progress_every=10, stream=lines) == {"stopped": False, "epochs": 30}
        rows = _rows(out / "epochs.csv")
        assert [int(r["epoch"]) for r in rows] == list(range(30))
        apart = _rows(out / "epochs.after-checkpoint-20.csv")
        assert [int(r["epoch"]) for r in apart] == list(range(20, 25))  # the crashed tail, kept apart
        agent = ESMCAgent.load(str(out / "agent.zip"))
        assert agent.num_timesteps == 30 and int(agent.memory_sizes().sum()) > 0  # 20 + 10 epochs of memory
        assert set(rows[0]) >= {"utility_terms.motor_avg", "M1", "IR9", "battery_v", "branch"}
        # each row's branch and match count are those of the agent's own log (kept through the resume)
        log = agent.log.as_arrays()
        assert [int(r["branch"]) for r in rows] == log["branch"].tolist()
        assert [int(r["n_similar"]) for r in rows] == log["n_similar"].tolist() and max(log["n_similar"]) > 0
        assert [int(r["action"]) for r in rows] == log["action"].tolist()
    finally:
        server.close()


def test_speed_smoke():
    """``benchmarks.real speed`` with a tiny budget: every figure it reports is there (no timing asserted)."""
    from benchmarks.real import speed

    res = speed(0, seconds=0.2, x10_epochs=2, x1_epochs=1)
    assert res["twin_get_per_s_one_connection"] > 0 and res["lockstep_epochs_per_s"] > 0
    assert res["lockstep_epochs_per_s_data_reads"] > 0
    proc = res["twin_process"]
    assert proc["twin_get_per_s_one_connection"] > 0 and proc["lockstep_epochs_per_s"] > 0
    assert proc["twin_cpu_s_per_get"] >= 0 and "lockstep_twin_cpu_s_per_epoch" in proc
    assert res["wall_x1"]["epochs"] == 1 and res["wall_x10"]["epochs"] == 2
