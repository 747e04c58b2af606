"""The backends that execute the runs (:func:`execute`), and the resume's skip of complete runs:

- ``"process"`` (the default): ``jobs`` runs at a time in spawned processes (one BLAS thread each),
  or inline for ``jobs=1``; each run writes its files into ``<out>/runs`` itself. Ctrl-C (and a
  SIGTERM or SIGHUP to the driver) cancels the queued runs and ends the running ones (the workers
  ignore SIGINT; the driver sends them SIGTERM); every record stays valid, so the same command resumes.
- ``"ray"`` (``pip install "robotino-esmc[cluster]"``): each run is a Ray task with one CPU (its
  progress reported to a small actor, from which the driver draws a bar per running run), on a
  local Ray of ``jobs`` CPUs or, with ``address``, on an existing cluster. A task runs in a temporary
  folder of its worker and returns its files, which the driver writes into ``<out>/runs`` (the
  ``--out`` layout needs no shared file system); the files a run reads (Fig. 7's trained agent) go to
  the task with it. A task whose worker dies (killed, out of memory, node lost) is retried
  ``retries`` times; an exception inside a run is a bug and is not retried. The workers import
  ``benchmarks``, ``esmc_agent`` and ``robotino_env``: install the project on every node, or pass a
  Ray ``runtime_env`` that ships it.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.sweep.fingerprint import code_fingerprint, code_hashes, same_code
from benchmarks.sweep.protocol import Run
from benchmarks.sweep.record import load_record

BACKENDS = ("process", "ray")


def execute(runs: Sequence[Run], out: Path, jobs: int = 1, backend: str = "process", address: str | None = None,
            progress: bool = True, retries: int = 3, runtime_env: dict[str, Any] | None = None,
            describe: Callable[[dict[str, Any]], str] | None = None,
            optional: Callable[[Run], Sequence[str]] | None = None) -> dict[str, float]:
    """Run what is not complete yet, phase by phase (``run.phase``, default 0: a run of phase 1 may read
    the files of phase-0 runs, as Fig. 7's failure run reads its trained agent).

    :param jobs: runs at a time (process pool), or the CPUs of a local Ray.
    :param backend: ``"process"`` or ``"ray"``. :param address: Ray cluster to join (``"auto"``, or
        ``"ray://host:10001"``); None starts a local Ray with ``jobs`` CPUs.
    :param progress: an overall bar, and a bar per running run (process pool: each worker on its own
        screen line; Ray: drawn by the driver from the tasks' reports, where stderr is a terminal).
    :param retries: Ray: how often a task whose worker died is tried again.
    :param describe: the log line of a finished run's record.
    :param optional: a run's output roles that need not be there for it to count as complete
        (:func:`load_record`'s ``optional``), e.g. the model zips of records committed without them. A
        later-phase run must not read such a file of a skipped run (nothing checks that; the
        comparison's runs read none).
    :return: wall seconds spent per phase; raises ``SystemExit`` naming the failed runs (the complete
        ones are saved and skipped on a rerun).
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    out = Path(out)
    runs = list(dict.fromkeys(runs))
    todo, bare = [], 0  # bare: complete runs whose optional files are absent
    for r in runs:
        roles = optional(r) if optional else ()
        if load_record(r, out, optional=roles) is None:
            todo.append(r)
        elif any(not (out / "runs" / r.outputs()[k]).exists() for k in roles):
            bare += 1
    print(f"{len(runs)} runs: {len(runs) - len(todo)} complete (skipped"
          + (f"; {bare} of them without their optional files" if bare else "") + f"), {len(todo)} to run, "
          f"{jobs} job(s), backend {backend}; output in {out}", flush=True)
    spent: dict[str, float] = {}
    failures: list[tuple[str, BaseException]] = []
    phases = sorted({getattr(r, "phase", 0) for r in todo})
    with _stop_signals_as_ctrl_c():
        for phase in phases:
            batch = [r for r in todo if getattr(r, "phase", 0) == phase]
            failed = {name for name, _ in failures}
            blocked = [r for r in batch if set(getattr(r, "depends_on", lambda: [])()) & failed]
            for r in blocked:
                failures.append((r.name, RuntimeError("a run it depends on failed")))
            batch = [r for r in batch if r not in blocked]
            t0 = time.perf_counter()
            report = _reporter(failures, describe)
            if backend == "ray":
                _execute_ray(batch, out, jobs, progress, report, RayCluster(address, retries, runtime_env))
            else:
                _execute_pool(batch, out, jobs, progress, report)
            spent[f"phase{phase}"] = time.perf_counter() - t0
    if failures:
        raise SystemExit(f"{len(failures)} run(s) failed: {', '.join(n for n, _ in failures)}; the complete ones "
                         "are saved and are skipped on a rerun")
    return spent


@contextlib.contextmanager
def _stop_signals_as_ctrl_c():
    """SIGTERM and SIGHUP (``kill``, a closed terminal, a batch system ending a job) take Ctrl-C's path while
    the runs go: the queued runs are cancelled, the running ones ended, every record on disk stays valid
    and the same command resumes. Without it a SIGTERM ends the driver at once and leaves the pool's
    workers running on. A signal that is ignored (``nohup``'s SIGHUP) stays ignored; off the main
    thread, where Python cannot install handlers, nothing changes."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def as_ctrl_c(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            previous[sig] = signal.signal(sig, as_ctrl_c)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: what a backend calls for each finished run: (run, its record or None, the error or None)
Report = Callable[[Run, dict[str, Any] | None, BaseException | None], None]


def _reporter(failures: list, describe: Callable | None) -> Report:
    """Log each finished run (``describe`` of its record) and collect the failed ones in ``failures``."""
    from tqdm.auto import tqdm

    def report(run: Run, rec: dict | None, err: BaseException | None) -> None:
        if err is not None:
            failures.append((run.name, err))
            tqdm.write(f"{run.name}: FAILED: {err!r}")
        else:
            tqdm.write(f"{run.name}: {describe(rec) if describe else 'done'}")

    return report


_SLOT = None
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_thread_per_run() -> None:
    """One BLAS/OpenMP thread in this process (a worker: one core per run); must come before numpy
    loads its BLAS to take effect, so the packages' ``__init__`` call it first thing."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


def _init_worker(counter, pids) -> None:
    """Process-pool initializer: one core per run, a screen line for this worker's progress bars, its pid
    for the driver (which ends the workers on Ctrl-C), and SIGINT ignored: a terminal's Ctrl-C goes to
    the whole process group, and a worker that took it would fail its run and go on to the next one."""
    global _SLOT
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_thread_per_run()
    with counter.get_lock():
        counter.value += 1
        _SLOT = counter.value
        pids[_SLOT - 1] = os.getpid()


def _pool_task(run: Run, out: str, progress: bool) -> dict[str, Any]:
    return run.execute(Path(out), _SLOT if progress else None)


def _execute_pool(batch: list[Run], out: Path, jobs: int, progress: bool, report: Report) -> None:
    from tqdm.auto import tqdm

    overall = tqdm(total=len(batch), desc="runs", unit="run", disable=not progress or None, position=0)
    if jobs > 1 and len(batch) > 1:
        ctx = multiprocessing.get_context("spawn")
        counter, pids = ctx.Value("i", 0), ctx.Array("i", jobs)
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                                   initargs=(counter, pids))
        futures = {}
        try:
            futures = {pool.submit(_pool_task, r, str(out), progress): r for r in batch}
            for fut in as_completed(futures):
                err = fut.exception()
                report(futures[fut], None if err else fut.result(), err)
                overall.update(1)
        except KeyboardInterrupt:
            _stop_pool(pool, pids)
            overall.close()
            _interrupted(out, sum(f.done() and not f.cancelled() and f.exception() is None for f in futures))
        pool.shutdown(wait=True)
    else:
        finished = 0  # not overall.n: a disabled bar (--no-progress) counts nothing
        for r in batch:
            try:
                report(r, r.execute(out, 1 if progress else None), None)
                finished += 1
            except Exception as err:  # keep the others; the failed one reruns next time
                report(r, None, err)
            except KeyboardInterrupt:
                overall.close()
                _interrupted(out, finished)
            overall.update(1)
    overall.close()


def _stop_pool(pool: ProcessPoolExecutor, pids) -> None:
    """Ctrl-C (or SIGTERM, SIGHUP) on the process pool: drop the queued runs, end the running ones (SIGTERM,
    then SIGKILL after 5 s), without waiting for anything else. A second Ctrl-C or SIGTERM meanwhile is ignored, so it cannot leave the
    driver hanging half-way; the runs' files are written atomically, their record last, so every record
    on disk stays valid and the ended runs simply rerun on a resume."""
    import signal

    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        pool.shutdown(wait=False, cancel_futures=True)
        alive = [p for p in pids[:] if p > 0]
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in alive:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + 5.0
            while alive and time.monotonic() < deadline:
                alive = [p for p in alive if _running(p)]
                if alive:
                    time.sleep(0.05)
            if not alive:
                break
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _running(pid: int) -> bool:
    """Whether a child process still runs, without reaping it: the pool's own bookkeeping must be the one
    to collect the exit status. A worker reaped here would look alive to ``multiprocessing`` for ever
    (its ``waitpid`` fails, so ``is_alive()`` stays true), and the pool's shutdown, which sends one stop
    sentinel per live worker into a full queue, would then spin at interpreter exit."""
    try:
        return os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None
    except ChildProcessError:  # not our child, or collected already
        pass
    except (AttributeError, OSError):  # no os.waitid (macOS): a zombie counts as running, so the Ctrl-C
        pass  # path waits out its SIGTERM and SIGKILL deadlines, up to 10 s, before it exits
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _interrupted(out: Path, finished: int) -> None:
    raise SystemExit(f"interrupted (Ctrl-C or a stop signal): {finished} run(s) of this phase finished and saved, the rest "
                     f"cancelled or ended; every record in {Path(out) / 'runs'} is valid, so the same command "
                     "resumes where it stopped")


# ------------------------------------------------------------------------------------------ Ray
class _RayProgress:
    """A Ray actor holding each running task's (done, total): the tasks report, the driver draws."""

    def __init__(self) -> None:
        self.state: dict[str, tuple[int, int]] = {}

    def report(self, name: str, done: int, total: int) -> None:
        self.state[name] = (done, total)

    def snapshot(self) -> dict[str, tuple[int, int]]:
        return dict(self.state)


#: how often :func:`init_local_ray` tries to start Ray (the first try and the retries)
RAY_START_TRIES = 3


def init_local_ray(cpus: int, tries: int = RAY_START_TRIES, **kw: Any) -> None:
    """Start a Ray of our own with ``cpus`` CPUs, even where ``RAY_ADDRESS`` is set or a cluster runs on
    this machine (``ray.init()`` without ``address="local"`` would join it, and then refuses ``num_cpus``).

    On a loaded machine Ray's start can fail: its raylet gives the dashboard agent a fixed 15 s to
    write its port files and exits when that passes (ray-project/ray#65983; observed at load average
    5-6 on 2 cores, for ``ray start --head`` and for ``ray.init`` alike). Such a start, "timed out during
    startup", is tried again, ``tries`` times in all; then a RuntimeError says so and names the
    process-pool backend, which needs no Ray."""
    import ray

    for attempt in range(1, tries + 1):
        try:
            ray.init(address="local", num_cpus=cpus, **kw)
            return
        except Exception as err:  # Ray raises a bare Exception here
            if "timed out during startup" not in str(err):
                raise
            ray.shutdown()
            if attempt == tries:
                raise RuntimeError(
                    f"Ray did not start in {tries} tries ({err}); on a loaded machine its raylet can give up "
                    "waiting for its dashboard agent (ray-project/ray#65983): try again when the machine is "
                    "less busy, or use --backend process"
                ) from err
            print(f"Ray did not start (try {attempt} of {tries}: {err}); trying again", flush=True)


def _ray_task(run: Run, inputs: dict[str, bytes], progress=None) -> dict[str, bytes]:
    """One run in a temporary folder of the worker: its input files in, its files (record last) out;
    its progress to the ``progress`` actor, if one is given."""
    one_thread_per_run()
    with tempfile.TemporaryDirectory(prefix="sweep-") as tmp:
        runs = Path(tmp) / "runs"
        runs.mkdir()
        for name, data in inputs.items():
            (runs / name).write_bytes(data)
        sink = None if progress is None else (lambda done, total: progress.report.remote(run.name, done, total))
        run.execute(Path(tmp), sink)
        names = list(run.outputs().values()) + [f"{run.name}.json"]
        return {n: (runs / n).read_bytes() for n in names}


@dataclass(frozen=True)
class RayCluster:
    """Where the Ray backend runs its tasks: the cluster at ``address`` (None: a local Ray of the sweep's
    ``jobs`` CPUs), retrying a task whose worker died ``retries`` times, with the workers'
    ``runtime_env`` (None: the installed project)."""

    address: str | None = None
    retries: int = 3
    runtime_env: dict[str, Any] | None = None


def _execute_ray(batch: list[Run], out: Path, jobs: int, progress: bool, report: Report, cluster: RayCluster) -> None:
    try:
        import ray
    except ImportError as err:
        raise SystemExit('--backend ray needs Ray: pip install "robotino-esmc[cluster]" (or pip install ray)') from err
    from tqdm.auto import tqdm

    from benchmarks.common import atomic_write

    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True}
        if cluster.runtime_env:
            kw["runtime_env"] = cluster.runtime_env
        if cluster.address:
            ray.init(address=cluster.address, **kw)
        else:
            init_local_ray(jobs, **kw)
    try:
        task = ray.remote(num_cpus=1, max_retries=cluster.retries, retry_exceptions=False)(_ray_task)
        show = progress and sys.stderr.isatty()
        actor = ray.remote(num_cpus=0)(_RayProgress).remote() if show else None
        runs_dir = out / "runs"
        pending = {}
        for r in batch:
            needs = getattr(r, "inputs", lambda: [])()
            pending[task.remote(r, {n: (runs_dir / n).read_bytes() for n in needs}, actor)] = r
        overall = tqdm(total=len(batch), desc="runs (ray)", unit="run", disable=not progress or None, position=0)
        bars: dict[str, Any] = {}
        slots: dict[str, int] = {}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=2.0 if show else None)
            if show:  # a bar per running run, from what the tasks reported
                for name, (done, total) in ray.get(actor.snapshot.remote()).items():
                    if name not in bars and done < total:
                        free = min(set(range(1, len(slots) + 2)) - set(slots.values()))
                        slots[name] = free
                        bars[name] = tqdm(total=total, desc=name[-60:], unit="step", leave=False, position=free)
                    if name in bars and done > bars[name].n:
                        bars[name].update(done - bars[name].n)
            if not ready:
                continue
            ref = ready[0]
            r = pending.pop(ref)
            if r.name in bars:
                bars.pop(r.name).close()
                slots.pop(r.name)
            try:
                files = ray.get(ref)
            except Exception as err:  # the run raised, or its worker died more than `retries` times
                report(r, None, err)
            else:
                record = files.pop(f"{r.name}.json")
                parsed = json.loads(record)
                code = code_fingerprint(r)
                if not same_code(parsed, code):  # a node with other code (or MuJoCo, or model files) installed
                    report(r, None, RuntimeError(f"its worker ran other code ({code_hashes(parsed.get('code'))}) "
                                                 f"than the driver ({code_hashes(code)}); install the same "
                                                 "checkout and library versions on every node"))
                    overall.update(1)
                    continue
                for name, data in files.items():
                    atomic_write(runs_dir / name, lambda p, d=data: p.write_bytes(d))
                atomic_write(runs_dir / f"{r.name}.json", lambda p: p.write_bytes(record))  # last: complete
                report(r, parsed, None)
            overall.update(1)
        overall.close()
    finally:
        if started:
            ray.shutdown()
