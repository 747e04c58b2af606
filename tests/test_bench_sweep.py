"""benchmarks.sweep: resume by config and code hash, phases, and the Ray backend (a 2-worker local Ray
gives the process pool's results, and a task whose worker dies is retried)."""

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from benchmarks import compare, sweep
from benchmarks.common import write_json, write_text
from helpers import default_sighup


@dataclass(frozen=True)
class SquareRun:
    """A toy run: writes n^2 into its file; with ``die_once`` its first attempt kills its own process."""

    n: int
    marker: str = ""  # a file whose absence means "first attempt"
    phase: int = 0

    @property
    def name(self) -> str:
        return f"square{self.n}"

    def config(self) -> dict:
        return {"n": self.n}

    def outputs(self) -> dict:
        return {"txt": f"{self.name}.txt"}

    def execute(self, out: Path, progress=None) -> dict:
        if self.marker and not os.path.exists(self.marker):
            Path(self.marker).write_text("died once")
            os._exit(1)  # the worker dies, as on an out-of-memory kill
        runs = Path(out) / "runs"
        write_text(runs / f"{self.name}.txt", str(self.n ** 2))
        record = {"complete": True, "config": self.config(), "code": sweep.code_fingerprint(), "pid": os.getpid()}
        write_json(runs / f"{self.name}.json", record)
        return record


def test_resume_needs_same_config_same_code_and_every_file(tmp_path, capsys):
    runs = [SquareRun(2), SquareRun(3)]
    sweep.execute(runs, tmp_path, progress=False)
    assert (tmp_path / "runs" / "square3.txt").read_text() == "9"
    sweep.execute(runs, tmp_path, progress=False)
    assert "2 complete (skipped), 0 to run" in capsys.readouterr().out
    assert sweep.load_record(SquareRun(2), tmp_path) is not None
    (tmp_path / "runs" / "square2.txt").unlink()
    assert sweep.load_record(SquareRun(2), tmp_path) is None  # a file missing
    assert sweep.load_record(SquareRun(2), tmp_path, data_only=()) is not None  # for a replot: the record is enough
    rec = json.loads((tmp_path / "runs" / "square3.json").read_text())
    rec["code"]["robotino_env"]["sha256"] = "f" * 16
    (tmp_path / "runs" / "square3.json").write_text(json.dumps(rec))
    assert sweep.load_record(SquareRun(3), tmp_path) is None  # other code
    sweep.execute(runs, tmp_path, progress=False)
    assert "0 complete (skipped), 2 to run" in capsys.readouterr().out


def test_code_fingerprint_covers_the_modules_a_run_imports_and_no_other(tmp_path, monkeypatch):
    pkg = tmp_path / "fakepkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .sub import kernels\n\ndef lazy():\n    from . import late\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "kernels.py").write_text("X = 1\n")
    (pkg / "late.py").write_text("Y = 1\n")  # imported inside a function only: still counts
    (pkg / "twin.py").write_text("import fakepkg\nZ = 1\n")  # a REST client no simulated run imports
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sweep.fingerprint, "CODE_PACKAGES", ("fakepkg",))
    assert [p.relative_to(pkg).as_posix() for p in sweep.simulated_modules("fakepkg")] == [
        "__init__.py", "late.py", "sub/__init__.py", "sub/kernels.py"]
    before = sweep.code_fingerprint()["fakepkg"]["sha256"]
    for f, text in [("sub/kernels.py", "X = 2\n"), ("late.py", "Y = 2\n")]:  # a change in a subpackage (as
        (pkg / f).write_text(text)                                           # esmc_agent/compiled/), a lazy import
        assert sweep.code_fingerprint()["fakepkg"]["sha256"] != before, f
        (pkg / f).write_text(text.replace("2", "1"))
    assert sweep.code_fingerprint()["fakepkg"]["sha256"] == before
    # documentation is not code: a docstring, comment lines and blank lines change no hash
    (pkg / "late.py").write_text('"""The late module."""\n\n# a comment\ndef f():\n    """What f does."""\n    return 1\n')
    with_docs = sweep.code_fingerprint()["fakepkg"]["sha256"]
    (pkg / "late.py").write_text('"""The late module,\nreworded."""\n# another comment\n\n\ndef f():\n    """f, said otherwise."""\n    return 1\n')
    assert sweep.code_fingerprint()["fakepkg"]["sha256"] == with_docs
    (pkg / "late.py").write_text('"""The late module."""\ndef f():\n    """What f does."""\n    return 2\n')
    assert sweep.code_fingerprint()["fakepkg"]["sha256"] != with_docs  # the code changed
    (pkg / "late.py").write_text("Y = 1\n")
    assert sweep.code_fingerprint()["fakepkg"]["sha256"] == before
    (pkg / "twin.py").write_text("import fakepkg\nZ = 2  # the real robot's client changed\n")
    (pkg / "server.py").write_text("S = 1\n")  # a new module nothing imports
    assert sweep.code_fingerprint()["fakepkg"]["sha256"] == before
    monkeypatch.undo()
    fp = sweep.code_fingerprint()
    assert set(fp) == {"esmc_agent", "robotino_env", "model", "libraries", "fingerprint"}
    assert all(len(fp[k]["sha256"]) == 16 for k in ("esmc_agent", "robotino_env", "model", "libraries"))
    names = {p.name for p in sweep.simulated_modules("robotino_env")}
    assert {"__init__.py", "robotino_box.py", "wrappers.py", "drive.py"} <= names  # (wrappers: via benchmarks)
    # benchmarks.real imports the REST client, the twin and the API2 binding; no sweep does
    assert not names & {"twin.py", "rest.py", "real.py", "api2.py"}, names


def test_code_fingerprint_follows_the_sweeps_not_every_benchmark(tmp_path, monkeypatch):
    pkg, bench = tmp_path / "fakepkg2", tmp_path / "fakebench"
    pkg.mkdir()
    bench.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "core.py").write_text("X = 1\n")
    (pkg / "twin.py").write_text("Z = 1\n")
    (bench / "__init__.py").write_text("")
    (bench / "sim.py").write_text("from . import helpers\n")
    (bench / "helpers.py").write_text("def make():\n    from fakepkg2.core import X\n")  # a sweep, one hop away
    (bench / "realrun.py").write_text("from fakepkg2 import twin\n")  # a real robot's runs: no sweep
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sweep.fingerprint, "CODE_PACKAGES", ("fakepkg2",))
    monkeypatch.setattr(sweep.fingerprint, "SIMULATION_ENTRIES", ("fakebench.sim",))
    assert [p.name for p in sweep.simulated_modules("fakepkg2", ("fakebench.sim",))] == ["__init__.py", "core.py"]
    before = sweep.code_fingerprint()["fakepkg2"]["sha256"]
    (pkg / "twin.py").write_text("Z = 2\n")
    assert sweep.code_fingerprint()["fakepkg2"]["sha256"] == before
    (pkg / "core.py").write_text("X = 2\n")
    assert sweep.code_fingerprint()["fakepkg2"]["sha256"] != before


@dataclass(frozen=True)
class ZipRun(SquareRun):
    """SquareRun with a second output, as a comparison run's model zip beside its curve, and a check of its
    own files, as a comparison run's row count."""

    def outputs(self) -> dict:
        return {"txt": f"{self.name}.txt", "model": f"{self.name}.model.zip"}

    def check(self, record: dict, out: Path) -> bool:
        return (Path(out) / "runs" / f"{self.name}.txt").read_text() == str(self.n ** 2)

    def execute(self, out: Path, progress=None) -> dict:
        write_text(Path(out) / "runs" / f"{self.name}.model.zip", "weights")
        return super().execute(out, progress)


def test_a_resume_may_go_on_without_optional_files_but_not_with_other_code(tmp_path, capsys):
    """Records committed without their model zips (to go on with a sweep on another machine) count as done
    with ``optional``, and only then; the curve, the config and the code must still match."""
    runs = [ZipRun(2), ZipRun(3)]
    sweep.execute(runs, tmp_path, progress=False)
    for r in runs:
        (tmp_path / "runs" / r.outputs()["model"]).unlink()
    assert sweep.load_record(ZipRun(2), tmp_path) is None
    assert sweep.load_record(ZipRun(2), tmp_path, optional=["model"]) is not None
    path = tmp_path / "runs" / "square2.json"
    kept = path.read_text()
    path.write_text(json.dumps({**json.loads(kept), "config": {"n": 99}}))  # another config
    assert sweep.load_record(ZipRun(2), tmp_path, optional=["model"]) is None
    path.write_text(kept)
    (tmp_path / "runs" / "square2.txt").write_text("5")  # a curve cut short: the run's own check
    assert sweep.load_record(ZipRun(2), tmp_path, optional=["model"]) is None
    (tmp_path / "runs" / "square2.txt").write_text("4")
    rec = json.loads((tmp_path / "runs" / "square3.json").read_text())
    rec["code"]["esmc_agent"]["sha256"] = "f" * 16
    (tmp_path / "runs" / "square3.json").write_text(json.dumps(rec))
    capsys.readouterr()
    sweep.execute(runs, tmp_path, progress=False, optional=lambda r: ["model"])
    assert "1 complete (skipped; 1 of them without their optional files), 1 to run" in capsys.readouterr().out  # square3: other code
    sweep.execute(runs, tmp_path, progress=False)  # without optional: square2 has no zip, so it runs again
    assert "1 complete (skipped), 1 to run" in capsys.readouterr().out
    (tmp_path / "runs" / "square2.txt").unlink()
    assert sweep.load_record(ZipRun(2), tmp_path, optional=["model"]) is None  # the curve is not optional


def test_compare_models_optional_names_the_zips_only():
    from benchmarks.compare import cli

    args = cli.parse_args(["--quick", "--agents", "esmc", "random", "--models-optional"])
    assert args.models_optional
    specs = cli.run_specs(args, must_exist=False)
    roles = {s.agent: cli._model_roles(s) for s in specs}
    assert roles["random"] == []
    esmc = next(s for s in specs if s.agent == "esmc")
    assert roles["esmc"] and set(roles["esmc"]) == set(esmc.outputs()) - {"csv"}
    assert not cli.parse_args(["--quick"]).models_optional


@dataclass(frozen=True)
class InterruptedRun(SquareRun):
    """SquareRun whose run n = 2 is interrupted (as by Ctrl-C or a stop signal) while it runs."""

    def execute(self, out: Path, progress=None) -> dict:
        if self.n == 2:
            raise KeyboardInterrupt
        return super().execute(out, progress)


def test_an_interrupted_inline_sweep_counts_its_finished_runs_without_a_progress_bar(tmp_path):
    """--jobs 1 with progress off: the stop message counts the runs that finished and were saved (a
    disabled bar counts nothing), and those are the records on disk."""
    runs = [InterruptedRun(n) for n in range(4)]
    with pytest.raises(SystemExit, match=r"interrupted \(Ctrl-C or a stop signal\): 2 run\(s\) of this phase finished"):
        sweep.execute(runs, tmp_path, jobs=1, progress=False)
    assert sorted(p.name for p in (tmp_path / "runs").glob("*.json")) == ["square0.json", "square1.json"]


@dataclass(frozen=True)
class ModelRun(SquareRun):
    """SquareRun on a scene of its own, as a comparison run with ``--env-kwargs '{"xml_file": ...}'``."""

    xml: str = ""

    def model_xml(self):
        return self.xml or None

    def execute(self, out: Path, progress=None) -> dict:
        record = super().execute(out, progress)
        record["code"] = sweep.code_fingerprint(self)
        write_json(Path(out) / "runs" / f"{self.name}.json", record)
        return record


def test_resume_sees_the_model_files_and_mujocos_version(tmp_path, monkeypatch, capsys):
    """A changed floor friction in a user's scene, a changed included robot file or another MuJoCo release
    reruns the run; so does a record of fingerprint version 1 (before this check), which a replot still reads."""
    import shutil

    from robotino_env.assets_path import asset_path

    scene_dir = tmp_path / "model"
    shutil.copytree(asset_path("robotino"), scene_dir)
    scene = scene_dir / "scene.xml"
    assert [p.name for p in sweep.model_files(scene)] == ["scene.xml", "robotino.xml"]
    assert [p.name for p in sweep.model_files()] == ["scene.xml", "robotino.xml"]  # the bundled scene
    run = ModelRun(7, xml=str(scene))
    out = tmp_path / "out"
    sweep.execute([run], out, progress=False)
    assert sweep.load_record(run, out) is not None
    rec = json.loads((out / "runs" / "square7.json").read_text())
    assert rec["code"]["model"]["path"] == str(scene.resolve()) and rec["code"]["model"]["files"] == 2
    text = scene.read_text()
    assert 'friction="0.5 0.005' in text
    scene.write_text(text.replace('friction="0.5 0.005', 'friction="0.8 0.005', 1))  # another floor
    assert sweep.load_record(run, out) is None
    scene.write_text(text)
    assert sweep.load_record(run, out) is not None
    robot = scene_dir / "robotino.xml"
    robot.write_text(robot.read_text().replace("</mujoco>", "<!-- retuned -->\n</mujoco>"))
    assert sweep.load_record(run, out) is None  # a file the scene includes
    sweep.execute([run], out, progress=False)
    assert "0 complete (skipped), 1 to run" in capsys.readouterr().out
    assert sweep.load_record(run, out) is not None
    real = sweep.fingerprint._version
    monkeypatch.setattr(sweep.fingerprint, "_version", lambda d, part: "4.2.0" if d == "mujoco" else real(d, part))
    assert sweep.load_record(run, out) is None  # another MuJoCo release
    monkeypatch.undo()
    old = {k: v for k, v in rec["code"].items() if k in ("esmc_agent", "robotino_env")}  # version 1's record
    (out / "runs" / "square7.json").write_text(json.dumps({**rec, "code": old}))
    assert sweep.load_record(run, out) is None
    assert sweep.load_record(run, out, data_only=("txt",)) is not None  # --replot still draws it


def test_bad_backend_and_jobs(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        sweep.execute([SquareRun(1)], tmp_path, backend="slurm")
    with pytest.raises(ValueError, match="jobs"):
        sweep.execute([SquareRun(1)], tmp_path, jobs=0)


SLEEP_RUN = """
import os, sys, time
from dataclasses import dataclass
from pathlib import Path

from benchmarks import sweep
from benchmarks.common import write_json, write_text


@dataclass(frozen=True)
class SleepRun:
    n: int

    @property
    def name(self):
        return f"sleep{self.n}"

    def config(self):
        return {"n": self.n}

    def outputs(self):
        return {"txt": f"{self.name}.txt"}

    def execute(self, out, progress=None):
        runs = Path(out) / "runs"
        runs.mkdir(parents=True, exist_ok=True)
        (runs / f"{self.name}.started").write_text(str(os.getpid()))
        time.sleep(0.5 if self.n == 0 else 30.0)  # run 0 ends at once, the others take long
        write_text(runs / f"{self.name}.txt", str(self.n))
        record = {"complete": True, "config": self.config(), "code": sweep.code_fingerprint()}
        write_json(runs / f"{self.name}.json", record)
        return record


if __name__ == "__main__":
    sweep.execute([SleepRun(n) for n in range(6)], Path(sys.argv[1]), jobs=2, progress=False)
"""


def _interrupt_pool_sweep(tmp_path, signals: int, sig: str = "SIGINT"):
    """A process-pool sweep of 6 runs, 2 at a time, in a process group of its own; once run 0 has ended
    and two long runs are running, SIGINT to the whole group (as a terminal's Ctrl-C), ``signals`` times,
    or another signal to the driver alone (as ``kill PID``)."""
    import signal
    import subprocess
    import time

    (tmp_path / "sleeprun.py").write_text(SLEEP_RUN)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1]), str(tmp_path)])}
    proc = subprocess.Popen([sys.executable, "sleeprun.py", str(out)], cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sighup)  # under nohup the child would inherit an ignored SIGHUP
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while not ((runs / "sleep0.json").exists() and len(list(runs.glob("*.started"))) >= 3):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    time.sleep(0.5)
    workers = {int(p.read_text()) for p in runs.glob("*.started")}
    for _ in range(signals):
        if sig == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, getattr(signal, sig))
        time.sleep(0.2)
    t0 = time.monotonic()
    try:
        _, err = proc.communicate(timeout=20)  # the long runs would take 30 s each, the queued ones 60 s more
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("the sweep did not stop within 20 s of Ctrl-C")
    return out, proc.returncode, err, time.monotonic() - t0, workers


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("signals, sig", [(1, "SIGINT"), (2, "SIGINT"), (1, "SIGTERM"), (2, "SIGTERM"), (1, "SIGHUP")])
def test_ctrl_c_stops_a_process_pool_sweep_and_it_resumes(tmp_path, signals, sig):
    """Ctrl-C (once, or twice), or SIGTERM or SIGHUP to the driver alone, cancels the queued runs and ends the
    running ones within seconds; the records on disk stay valid and the same command reruns exactly the
    runs that had not finished."""
    import importlib
    import time

    out, code, err, took, workers = _interrupt_pool_sweep(tmp_path, signals, sig)
    assert code != 0 and "interrupted (Ctrl-C or a stop signal)" in err and "resumes" in err, err[-2000:]
    runs = out / "runs"
    started = sorted(p.stem for p in runs.glob("*.started"))
    assert started == ["sleep0", "sleep1", "sleep2"]  # no queued run started after the Ctrl-C
    assert sorted(p.name for p in runs.glob("*.json")) == ["sleep0.json"]
    time.sleep(1.0)
    assert not [pid for pid in workers if _alive(pid)], "a worker outlived the Ctrl-C"
    sys.path.insert(0, str(tmp_path))
    try:
        sleeprun = importlib.import_module("sleeprun")
        todo = [r for r in (sleeprun.SleepRun(n) for n in range(6)) if sweep.load_record(r, out) is None]
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("sleeprun", None)
    assert [r.n for r in todo] == [1, 2, 3, 4, 5]  # resume: run 0 is kept, everything else reruns


def test_init_local_ray_tries_again_when_the_start_times_out(monkeypatch, capsys):
    """Ray's start that times out under load (ray-project/ray#65983) is tried again; another error is not."""
    import types

    calls = []

    def flaky(fail_times, message):
        def init(**kw):
            calls.append(kw)
            if len([c for c in calls if c != "shutdown"]) <= fail_times:
                raise Exception(message)
        return init

    fake = types.SimpleNamespace(shutdown=lambda: calls.append("shutdown"))
    monkeypatch.setitem(sys.modules, "ray", fake)
    timeout = "The current node timed out during startup. This could happen because ..."
    fake.init = flaky(2, timeout)
    sweep.init_local_ray(2, include_dashboard=False)
    assert calls == [{"address": "local", "num_cpus": 2, "include_dashboard": False}, "shutdown"] * 2 + [
        {"address": "local", "num_cpus": 2, "include_dashboard": False}]
    assert "try 2 of 3" in capsys.readouterr().out
    calls.clear()
    fake.init = flaky(3, timeout)
    with pytest.raises(RuntimeError, match="did not start in 3 tries.*--backend process"):
        sweep.init_local_ray(2)
    assert len([c for c in calls if c != "shutdown"]) == 3
    calls.clear()
    fake.init = flaky(1, "num_cpus must not be provided")  # not a start that timed out: raised at once
    with pytest.raises(Exception, match="num_cpus must not"):
        sweep.init_local_ray(2)
    assert len(calls) == 1


ray = pytest.importorskip("ray", reason="the Ray backend needs the cluster extra")


@pytest.fixture(scope="module")
def local_ray():
    """A Ray of the tests' own with 2 CPUs, started as the product starts one (``sweep.init_local_ray``),
    so that a Ray cluster running on the machine (or ``RAY_ADDRESS`` pointing at one) is never joined."""
    import ray.cloudpickle

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/
    mp = pytest.MonkeyPatch()
    mp.setenv("RAY_ADDRESS", "127.0.0.1:9")  # a cluster that is not there: joining it would fail
    try:
        sweep.init_local_ray(2, include_dashboard=False, log_to_driver=False)
    finally:
        mp.undo()
    yield
    ray.shutdown()


def test_the_tests_ray_is_a_local_one_of_two_cpus(local_ray):
    """Joining a running cluster (``ray start --head --num-cpus 1``) would give its CPUs, or fail."""
    assert ray.cluster_resources().get("CPU") == 2


def test_ray_sweep_equals_the_process_pool(local_ray, tmp_path):
    # (the eSMC on Ray: test_paper_fig7_on_ray_equals_the_process_run)
    argv = ["--agents", "random", "ppo", "--hp-sets", "default", "--inputs", "plain", "--steps", "48",
            "--bin", "16", "--window", "16", "--checkpoints", "16", "--seeds", "1", "--eval-episodes", "1",
            "--eval-steps", "8", "--bootstrap-reps", "100", "--no-progress"]
    # the pool side inline (--jobs 1): test_bench_compare's test_parallel_jobs_match_inline_... shows the pool equals it
    pool = compare.main(argv + ["--out", str(tmp_path / "pool"), "--jobs", "1"])
    rayed = compare.main(argv + ["--out", str(tmp_path / "ray"), "--jobs", "2", "--backend", "ray"])
    files = sorted(p.name for p in (tmp_path / "pool" / "runs").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "ray" / "runs").iterdir())
    assert len([f for f in files if f.endswith(".csv")]) == 3  # 2 agents + PPO's run of the checkpoint's budget
    for name in files:
        if name.endswith(".csv"):
            assert (tmp_path / "pool" / "runs" / name).read_text() == (tmp_path / "ray" / "runs" / name).read_text()
        elif name.endswith(".json"):
            a, b = (json.loads((tmp_path / d / "runs" / name).read_text()) for d in ("pool", "ray"))
            assert a["eval"] == b["eval"] and a["config"] == b["config"] and a["code"] == b["code"]
    for g, h in zip(pool["groups"], rayed["groups"]):
        assert g["checkpoints"] == h["checkpoints"] and g["sustained"] == h["sustained"]


def test_ray_retries_a_task_whose_worker_died(local_ray, tmp_path):
    marker = tmp_path / "died"
    sweep.execute([SquareRun(4, marker=str(marker)), SquareRun(5)], tmp_path / "out", backend="ray", progress=False,
                  retries=2)
    assert marker.read_text() == "died once"  # the first attempt did die
    assert (tmp_path / "out" / "runs" / "square4.txt").read_text() == "16"
    assert sweep.load_record(SquareRun(4, marker=str(marker)), tmp_path / "out") is not None


def test_ray_gives_up_after_the_retries(local_ray, tmp_path):
    marker = tmp_path / "died"
    with pytest.raises(SystemExit, match="square6"):
        sweep.execute([SquareRun(6, marker=str(marker))], tmp_path / "out", backend="ray", progress=False, retries=0)


def test_paper_fig7_on_ray_equals_the_process_run(local_ray, tmp_path):
    """Fig. 7's failure run reads its base run's agent: on Ray that file travels to the task."""
    from benchmarks.paper import cli, config
    from benchmarks.paper.runs import FailureRun, files

    argv = ["fig7", "--quick", "--seeds", "1", "--no-progress"]
    cli.main(argv + ["--out", str(tmp_path / "pool")])
    cli.main(argv + ["--out", str(tmp_path / "ray"), "--backend", "ray"])
    q = config.QUICK
    steps, after = (int(q[k] * config.STEPS_PER_MIN) for k in ("minutes", "after_min"))
    fr = FailureRun(0, steps, after, q["fail_start_min"] * 60, q["fail_end_min"] * 60, 10)
    for run in (fr.base, fr):
        a, b = files(run, tmp_path / "pool"), files(run, tmp_path / "ray")
        for key in ("csv", "trace"):  # (the agent zips differ in their time stamps only)
            if key in a:
                assert a[key].read_bytes() == b[key].read_bytes(), (run.name, key)
        assert all(p.exists() for p in b.values())


def _exit_3():
    raise SystemExit(3)


def test_the_ctrl_c_liveness_check_leaves_the_exit_status_to_multiprocessing():
    """The Ctrl-C path polls the workers it ended without reaping them: a worker it reaped would stay
    alive to ``multiprocessing`` for ever, and the pool's shutdown at exit would wait on it without end."""
    import multiprocessing
    import time

    from benchmarks.sweep.runners import _running

    proc = multiprocessing.get_context("spawn").Process(target=_exit_3)
    proc.start()
    deadline = time.monotonic() + 60
    while _running(proc.pid):
        assert time.monotonic() < deadline, "the child did not end"
        time.sleep(0.05)
    proc.join(10)
    assert not proc.is_alive() and proc.exitcode == 3
