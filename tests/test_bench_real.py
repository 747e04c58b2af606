"""benchmarks.real: per-epoch rows as they happen, checkpoints, and a resume after a crash (lockstep twin)."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from benchmarks.real import EVENTS, FIXED, TERMS, _columns, main, run
from helpers import default_sighup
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


def _cfg(port, **kw):
    cfg = {"host": "127.0.0.1", "port": port, "time_scale": 1.0, "currents": "sim", "api2_library": None,
           "sim": False, "minutes": 0.25, "metric": "correlation", "seed": 0, "checkpoint_every": 10}  # fmt: skip
    return {**cfg, **kw}


# ---------------------------------------------------------------------- SIGTERM and SIGHUP
def _wait_for_rows(path, n, proc, timeout=120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and sum(1 for _ in open(path)) > n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError(f"no {n} rows in {path} after {timeout} s")


@pytest.mark.parametrize("signum,clock", [(signal.SIGTERM, "lockstep"), (signal.SIGHUP, "wall")])
def test_a_stop_signal_sends_zero_within_50_ms_writes_the_checkpoint_and_ends_by_the_signal(tmp_path, signum, clock):
    """``python -m benchmarks.real`` against a twin started here, stopped by SIGTERM (a lockstep twin) or
    SIGHUP (a wall-clock twin at time scale 1): the twin's log has a zero command within 50 ms of the
    signal (its wall times against the time the signal was sent) and nothing but zeros from 50 ms on;
    the process ends killed by the signal; the checkpoint holds every row, the last marked; --resume
    goes on from there."""
    server = start_twin(clock=clock, seed=0)
    out = tmp_path / "run"
    try:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
        proc = subprocess.Popen([sys.executable, "-m", "benchmarks.real", "--host", "127.0.0.1", "--port",
                                 str(server.port), "--minutes", "80", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                preexec_fn=default_sighup)  # fmt: skip
        _wait_for_rows(out / "epochs.csv", 4, proc)
        t_signal = time.time()
        proc.send_signal(signum)
        output, _ = proc.communicate(timeout=60)
        assert proc.returncode == -signum, output
        log = [e for e in server.sim.log if e["kind"] == "omnidrive" and e["wall"] >= t_signal]
        zeros = [e["wall"] - t_signal for e in log if e["v"] == [0.0, 0.0, 0.0]]
        assert zeros and zeros[0] < 0.05, (zeros[:3], log[:5])
        assert not [e for e in log if any(e["v"]) and e["wall"] - t_signal >= 0.05], log
        latency_ms = 1000 * zeros[0]
        print(f"{signal.Signals(signum).name}: first zero {latency_ms:.1f} ms after the signal")
        rows = _rows(out / "epochs.csv")
        assert json.loads((out / "checkpoint.json").read_text())["epochs"] == len(rows)
        assert [int(r["epoch"]) for r in rows] == list(range(len(rows)))
        # the epoch the signal came in is marked; a signal that lands after the last row was written and
        # before the next epoch began (the checkpoint's save, the progress line) finds no epoch to mark
        assert rows[-1]["halted"] in (signal.Signals(signum).name, "") and not any(r["halted"] for r in rows[:-1])
        assert f"{signal.Signals(signum).name}: stopped after epoch {len(rows) - 1}" in output
        n = len(rows)
        main(["--resume", str(out), "--minutes", str((n + 2) / 120)])  # two more epochs
        rows = _rows(out / "epochs.csv")
        assert [int(r["epoch"]) for r in rows] == list(range(n + 2)) and not rows[-1]["halted"]
    finally:
        server.close()


# ---------------------------------------------------------------------- what kept the robot moving
def test_watchdog_stops_are_counted_in_the_csv_and_on_the_progress_line(tmp_path, monkeypatch):
    from robotino_env import real_safety as real

    monkeypatch.setattr(real, "KEEPALIVE_S", 10.0)  # a keep-alive post a second: the 20 ms watchdog stops it
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    try:
        lines = io.StringIO()
        res = run(_cfg(server.port, time_scale=10.0, minutes=12 / 120), tmp_path / "run", progress_every=6,
                  stream=lines)  # fmt: skip
        assert res == {"stopped": False, "epochs": 12}
        rows = _rows(tmp_path / "run" / "epochs.csv")
        stops = sum(int(r["watchdog_stops"]) for r in rows)
        assert stops == server.sim.watchdog_stops > 0
        assert f"watchdog stops {stops} | keep-alive failures 0" in lines.getvalue()
        assert all(r["keepalive_failures"] == "0" and r["twin_error"] == "" for r in rows)
    finally:
        server.close()


def test_a_failed_twin_ends_the_run_with_its_row_and_a_checkpoint(tmp_path):
    server = start_twin(clock="lockstep", seed=0)
    try:
        out = tmp_path / "run"
        advance, calls = server.sim.advance, {"n": 0}

        def failing_later(*a, **k):  # the simulation fails in epoch 7, the eighth (5 advances an epoch)
            calls["n"] += 1
            if calls["n"] == 5 * 7 + 3:
                server.sim.error = "planted divergence"  # what a SimulationError leaves in the twin
            return advance(*a, **k)

        server.sim.advance = failing_later
        lines = io.StringIO()
        res = run(_cfg(server.port), out, stream=lines)
        assert res["stopped"] and "planted divergence" in res["twin_error"]
        rows = _rows(out / "epochs.csv")
        assert len(rows) == 8 and "planted divergence" in rows[-1]["twin_error"]
        assert not any(r["twin_error"] for r in rows[:-1])
        assert json.loads((out / "checkpoint.json").read_text())["epochs"] == len(rows)
        assert "--resume" in lines.getvalue()
    finally:
        server.close()


# ---------------------------------------------------------------------- the command line
def test_every_subcommand_help_works_and_explains_every_option(capsys):
    from benchmarks import real

    for argv, prog in ((["--help"], "python -m benchmarks.real"), (["speed", "--help"], "python -m benchmarks.real speed"),
                       (["summary", "--help"], "python -m benchmarks.real summary")):  # fmt: skip
        with pytest.raises(SystemExit) as got:
            main(argv)
        assert got.value.code == 0
        text = capsys.readouterr().out
        assert text.startswith(f"usage: {prog} "), text[:80]
        if argv == ["--help"]:
            assert "speed " in text and "summary " in text
    for name, make in real.PARSERS.items():
        parser = make()
        text = parser.format_help()
        for action in parser._actions:
            if action.dest != "help":
                assert action.help and len(action.help) > 10, (name, action.option_strings or action.dest)
                assert all(o in text for o in action.option_strings), (name, action.option_strings)


def test_no_function_of_benchmarks_real_takes_more_than_8_parameters():
    import inspect

    from benchmarks import real

    for name, fn in inspect.getmembers(real, inspect.isfunction):
        if fn.__module__ == real.__name__:
            assert len(inspect.signature(fn).parameters) <= 8, name


def test_errors_speak_command_line_options(tmp_path, capsys):
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    try:
        with pytest.raises(SystemExit) as got:
            main(["--host", "127.0.0.1", "--port", str(server.port), "--out", str(tmp_path / "a")])
        err = capsys.readouterr().err
        assert got.value.code == 2 and "--time-scale 10" in err and "time_scale" not in err, err
    finally:
        server.close()


def test_currents_auto_is_sim_on_a_twin(tmp_path, capsys):
    server = start_twin(clock="lockstep", seed=0)
    try:
        main(["--host", "127.0.0.1", "--port", str(server.port), "--minutes", str(3 / 120), "--out", str(tmp_path / "a")])
        assert json.loads((tmp_path / "a" / "config.json").read_text())["currents"] == "sim"
        assert "M1" in _rows(tmp_path / "a" / "epochs.csv")[0]
    finally:
        server.close()


def test_resume_takes_a_new_port_refuses_a_different_run_and_never_claims_a_stop(tmp_path, capsys):
    """--resume DIR --port P: the twin came back on another port. Options that define the run must agree.
    Without the new port, the error says that nothing was reached, not that the robot was stopped."""
    first = start_twin(clock="lockstep", seed=0)
    out = tmp_path / "run"
    try:
        run(_cfg(first.port, minutes=8 / 120, checkpoint_every=4), out, stop_after=5)
    finally:
        first.close()
    with pytest.raises(SystemExit) as got:
        main(["--resume", str(out)])  # config.json's port: nothing there any more
    err = capsys.readouterr().err
    assert got.value.code == 1 and "nothing was sent" in err and "stop" not in err.split("error:", 1)[1], err
    assert "--host and --port" in err
    with pytest.raises(SystemExit) as got:
        main(["--resume", str(out), "--seed", "3"])
    assert got.value.code == 2 and "--seed 3 differs from this run's 0" in capsys.readouterr().err
    second = start_twin(clock="lockstep", seed=0)
    try:
        main(["--resume", str(out), "--port", str(second.port)])
        assert [int(r["epoch"]) for r in _rows(out / "epochs.csv")] == list(range(8))
        cfg = json.loads((out / "config.json").read_text())
        assert cfg["port"] == second.port and cfg["resumed_with"][0]["options"] == {"--port": second.port}
    finally:
        second.close()


def test_an_old_csv_resumes_and_every_line_ends_in_lf(tmp_path):
    """An epochs.csv from before the event columns (and with csv's CRLF line ends) resumes: its rows gain
    the new columns, empty, and the whole file (and the one moved aside) ends its lines in LF only."""
    server = start_twin(clock="lockstep", seed=0)
    out = tmp_path / "run"
    try:
        run(_cfg(server.port), out, stop_after=13)
        rows = _rows(out / "epochs.csv")
        old_columns = [c for c in rows[0] if c not in EVENTS]
        with open(out / "epochs.csv", "w", newline="") as fh:  # as the code before them wrote it
            w = csv.DictWriter(fh, fieldnames=old_columns, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        assert b"\r\n" in (out / "epochs.csv").read_bytes()
        assert run(_cfg(server.port), out, resume=True)["epochs"] == 30
        for name in ("epochs.csv", "epochs.after-checkpoint-10.csv"):
            data = (out / name).read_bytes()
            assert b"\r" not in data, name
        rows = _rows(out / "epochs.csv")
        assert [int(r["epoch"]) for r in rows] == list(range(30))
        assert list(rows[0]) == _columns(tuple(old_columns[len(FIXED) + len(TERMS):]))
        assert rows[0]["ir_beyond_table"] == "" and rows[-1]["ir_beyond_table"] == "0"  # old rows: empty
    finally:
        server.close()


def test_sim_runs_the_default_env_and_an_older_run_folder_stays_on_v1(tmp_path, capsys, monkeypatch):
    """--sim runs RobotinoBox-v2 unless --sim-env says otherwise; a run folder whose config.json has no
    sim_env (made when --sim always ran RobotinoBox-v1) resumes on v1 and refuses another version."""
    import benchmarks.real as real

    made = []
    original = real.gym.make
    monkeypatch.setattr(real.gym, "make", lambda env_id, **kw: made.append(env_id) or original(env_id, **kw))
    main(["--sim", "--minutes", str(3 / 120), "--out", str(tmp_path / "a")])
    assert made == ["RobotinoBox-v2"]
    assert json.loads((tmp_path / "a" / "config.json").read_text())["sim_env"] == "RobotinoBox-v2"
    old = tmp_path / "old"
    run({**{k: d for k, (d, _) in real.SETTINGS.items() if k != "sim_env"}, "sim": True, "minutes": 4 / 120,
         "checkpoint_every": 2}, old, stop_after=3)  # fmt: skip
    cfg = json.loads((old / "config.json").read_text())
    assert "sim_env" not in cfg and made[-1] == "RobotinoBox-v1"
    with pytest.raises(SystemExit) as got:
        main(["--resume", str(old), "--sim-env", "RobotinoBox-v2"])
    assert got.value.code == 2 and "--sim-env RobotinoBox-v2 differs from this run's RobotinoBox-v1" in capsys.readouterr().err
    main(["--resume", str(old)])
    assert made[-1] == "RobotinoBox-v1"


def test_summary_names_the_run_and_curves_table_lays_out_its_windows(tmp_path):
    """summary: the collision rate per window from epochs.csv, by hand (bumper in epochs 0, 1 and 130 of
    240: 2/120 and 1/120 in 1-minute windows), and what the run was from its config.json; the table:
    one row per run, the simulation named by its version."""
    from benchmarks.real import curves_table, summary

    for name, cfg in (("sim", {"sim": True, "sim_env": "RobotinoBox-v2", "seed": 3}),
                      ("old", {"sim": True, "seed": 4}), ("twin", {"sim": False, "seed": 0})):
        run_dir = tmp_path / name
        run_dir.mkdir()
        lines = ["epoch,bumper,reward"] + [f"{e},{int(e in (0, 1, 130))},-0.5" for e in range(240)]
        (run_dir / "epochs.csv").write_text("\n".join(lines) + "\n")
        (run_dir / "config.json").write_text(json.dumps(cfg))
    curves = [summary(tmp_path / n, window_min=1.0) for n in ("sim", "old", "twin")]
    assert curves[0]["collision_rate"] == pytest.approx([2 / 120, 1 / 120]) and curves[0]["mean_reward"] == [-0.5, -0.5]
    assert [(c["sim"], c["sim_env"], c["seed"]) for c in curves] == [
        (True, "RobotinoBox-v2", 3), (True, "RobotinoBox-v1", 4), (False, None, 0)]
    assert curves_table(curves).splitlines() == [
        "| run | seed | 0-1 min | 1-2 min |", "|---|---|---|---|",
        "| RobotinoBox-v2 (`--sim`) | 3 | 0.017 | 0.008 |",
        "| RobotinoBox-v1 (`--sim`) | 4 | 0.017 | 0.008 |",
        "| RobotinoReal-v1 | 0 | 0.017 | 0.008 |"]


def test_the_real_robot_page_v2_curves_are_the_committed_summary():
    """docs/envs/real.md, "Measured": the RobotinoBox-v2 table through the twin is curves_table of the committed
    assets/data/real/curves-v2.jsonl."""
    from pathlib import Path

    from benchmarks.real import curves_table

    root = Path(__file__).resolve().parents[1]
    curves = [json.loads(line) for line in (root / "assets/data/real/curves-v2.jsonl").read_text().splitlines()]
    assert len(curves) == 4 and {c["epochs"] for c in curves} == {2400}
    block = (root / "docs" / "envs" / "real.md").read_text().split("<!-- real-v2-curves -->\n", 1)[1].split("<!-- /real-v2-curves -->")[0]
    assert block == curves_table(curves)
