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
    finally:
        server.close()
