"""The sweep runner of ``benchmarks.paper`` and ``benchmarks.compare``: run specs, resumable data, the
code hash, and the backends that execute the runs (a local process pool, or Ray).

A *run* is a frozen dataclass that knows everything its result depends on (:class:`Run`). Its files
live in ``<out>/runs/``: ``<name>.json`` (the record, written last, so it marks the run complete) and
the files the run lists in :meth:`Run.outputs`. A run is complete, and a rerun skips it, when its
record says ``complete``, holds the same ``config()``, was made by the same code, model files and
result-changing library versions (:func:`code_fingerprint`) and all its files are there
(:func:`load_record`); anything else is run again.

Backends (:func:`execute`):

- ``"process"`` (the default): ``jobs`` runs at a time in spawned processes (one BLAS thread each),
  or inline for ``jobs=1``; each run writes its files into ``<out>/runs`` itself. Ctrl-C cancels the
  queued runs and ends the running ones (the workers ignore SIGINT; the driver sends them SIGTERM);
  every record stays valid, so the same command resumes.
- ``"ray"`` (``pip install "robotino-esmc[cluster]"``): each run is a Ray task with one CPU (its
  progress reported to a small actor, from which the driver draws a bar per running run), on a
  local Ray of ``jobs`` CPUs or, with ``address``, on an existing cluster. A task runs in a temporary
  folder of its worker and returns its files, which the driver writes into ``<out>/runs`` (the
  ``--out`` layout needs no shared file system); the files a run reads (Fig. 7's trained agent) go to
  the task with it. A task whose worker dies (killed, out of memory, node lost) is retried
  ``retries`` times; an exception inside a run is a bug and is not retried. The workers import
  ``benchmarks``, ``esmc_agent`` and ``robotino_env``: install the project on every node, or pass a
  Ray ``runtime_env`` that ships it.

The module imports nothing but the standard library at its top, so that :func:`one_thread_per_run`
can run before numpy loads.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import json
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

BACKENDS = ("process", "ray")
#: the packages whose code a run's result depends on (hashed into every record)
CODE_PACKAGES = ("esmc_agent", "robotino_env")


@runtime_checkable
class Run(Protocol):
    """What the runner needs of a run (a frozen, picklable dataclass)."""

    @property
    def name(self) -> str:
        """Unique in its ``--out``; the stem of its files."""

    def config(self) -> dict[str, Any]:
        """Everything the result depends on, as plain JSON data (a changed config reruns the run)."""

    def outputs(self) -> dict[str, str]:
        """Its files besides ``<name>.json``, as {role: file name in runs/}."""

    def execute(self, out: Path, progress: int | None = None) -> dict[str, Any]:
        """Run it; write :meth:`outputs` into ``out/runs``, then the record ``<name>.json`` (with
        ``"complete": True``, ``"config"`` and ``"code"``); return the record. ``progress``: the
        screen line of a per-run progress bar, or None for none."""


#: library versions that change a run's numbers, as (distribution, how much of the version counts):
#: MuJoCo exactly (4.2.0 parts RobotinoBox-v1's stored trajectory from 4.0.1's at a wall contact, README);
#: numpy and Gymnasium by feature release (numpy may change a Generator's streams there, NEP 19; Gymnasium
#: changed its wrappers' semantics at 1.0). numba is left out: the tests assert that the compiled eSMC
#: plans what the numpy reference plans. A run adds its own (``run.libraries()``: SB3 and torch).
RESULT_LIBRARIES: tuple[tuple[str, str], ...] = (("mujoco", "exact"), ("numpy", "minor"), ("gymnasium", "minor"))
#: bump when what the fingerprint covers changes: records of an earlier version count as other code
#: (``--replot`` draws them with a warning, a resume reruns them). 1 (no "fingerprint" key): every .py
#: of esmc_agent and robotino_env. 2: the modules a simulated run imports, the model files, the libraries.
#: 3: as 2, with the modules followed from the sweeps (:data:`SIMULATION_ENTRIES`) instead of from every
#: module of ``benchmarks``, which had brought the real robot's client and the twin back in.
FINGERPRINT_VERSION = 3
_HASH_CACHE: dict[tuple, str] = {}


def code_fingerprint(run: Run | None = None) -> dict[str, dict[str, Any]]:
    """What a simulated run's numbers depend on besides its config: {part: {"path", "sha256", ...}} for

    - each of :data:`CODE_PACKAGES`: a SHA-256 over the package's modules that a simulated run imports
      (:func:`simulated_modules`: from the package's ``__init__``, the sweeps of :data:`SIMULATION_ENTRIES`
      and the run's own module, following every import statement, also those inside functions); a
      module only the rest imports (the real robot's client, the twin's server) is left out, so
      changing it reruns nothing;
    - ``model``: the MJCF scene the run's env loads (``run.model_xml()``, a user's ``xml_file``; default
      the bundled ``assets/robotino/scene.xml``) with every file it names (includes, meshes, textures);
    - ``libraries``: the versions of :data:`RESULT_LIBRARIES` and of ``run.libraries()``;
    - ``fingerprint``: :data:`FINGERPRINT_VERSION`.

    The resume check compares the hashes (:func:`code_hashes`), not the paths."""
    out: dict[str, dict[str, Any]] = {}
    for name in CODE_PACKAGES:
        root = Path(importlib.import_module(name).__file__).parent
        files = simulated_modules(name, _entries(run))
        out[name] = {"path": str(root), "sha256": _hash_files(root, files)}
    xml = getattr(run, "model_xml", lambda: None)() if run is not None else None
    out["model"] = model_fingerprint(xml)
    libs = dict(RESULT_LIBRARIES)
    libs.update(dict(getattr(run, "libraries", lambda: ())()) if run is not None else {})
    versions = {lib: _version(lib, part) for lib, part in sorted(libs.items())}
    out["libraries"] = {"path": "", "versions": versions,
                        "sha256": hashlib.sha256(json.dumps(versions, sort_keys=True).encode()).hexdigest()[:16]}
    out["fingerprint"] = {"path": "", "sha256": str(FINGERPRINT_VERSION)}
    return out


def _entries(run: Run | None) -> tuple[str, ...]:
    """Where a run's code starts: the sweeps, and the run's own module when it is not one of theirs."""
    own = type(run).__module__ if run is not None else None
    if own is None or own == "__main__" or any(own == e or own.startswith(e + ".") for e in SIMULATION_ENTRIES):
        return SIMULATION_ENTRIES
    return SIMULATION_ENTRIES + (own,)


@functools.lru_cache(maxsize=None)
def _version(dist: str, part: str) -> str:
    """The installed version (read once per process), whole or as major.minor."""
    from importlib import metadata

    try:
        v = metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"
    return v if part == "exact" else ".".join(v.split(".")[:2])


def _hash_files(root: Path, files: Iterable[Path]) -> str:
    """SHA-256 (16 hex digits) over the files' paths relative to ``root`` and their bytes (cached by size
    and modification time)."""
    files = sorted(set(files))
    key = tuple((str(f), *(lambda st: (st.st_size, st.st_mtime_ns))(f.stat())) if f.exists() else (str(f), -1, -1)
                for f in files) + (str(root),)
    if key not in _HASH_CACHE:
        h = hashlib.sha256()
        for f in files:
            rel = os.path.relpath(f, root).replace(os.sep, "/")
            h.update(rel.encode() + b"\0" + (f.read_bytes() if f.exists() else b"<missing>") + b"\0")
        _HASH_CACHE[key] = h.hexdigest()[:16]
    return _HASH_CACHE[key]


def _imports_of(path: Path, module: str, is_package: bool) -> set[str]:
    """The absolute names of the modules that the file's import statements name (anywhere in the file)."""
    import ast

    names: set[str] = set()
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parent = base[: len(base) - node.level + 1]
                mod = ".".join(parent + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)  # "from pkg import submodule"
    return names


#: the modules a simulated run's code starts from: the sweeps (and, in :func:`code_fingerprint`, the run's own
#: module). ``benchmarks.real`` (a real robot's runs), ``benchmarks.speed*`` and ``benchmarks.identify`` are not
#: sweeps: the package modules only they import (the REST client and twin, the API2 binding) rerun nothing.
SIMULATION_ENTRIES = ("benchmarks.compare", "benchmarks.paper")


def _module_file(module: str) -> Path | None:
    """The .py file of a module (a package's ``__init__.py``), found without importing it."""
    import importlib.util

    loaded = sys.modules.get(module)
    if loaded is not None:
        f = getattr(loaded, "__file__", None)
        return Path(f).resolve() if f and f.endswith(".py") else None
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):  # a parent that is no package, or a name that is no module
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin).resolve()


def simulated_modules(package: str, entries: Sequence[str] | None = None) -> list[Path]:
    """The package's .py files that a simulated run imports: the closure over every import statement
    (inside functions too; with each module its parent packages) from ``<package>/__init__`` and from
    ``entries`` (default :data:`SIMULATION_ENTRIES`), followed through the entries' own packages
    (``benchmarks``) and ``package``, never into other libraries."""
    entries = tuple(SIMULATION_ENTRIES if entries is None else entries)
    root = Path(importlib.import_module(package).__file__).parent
    tops = {package} | {e.split(".")[0] for e in entries}
    dirs = [root] + [f.parent for f in (_module_file(t) for t in sorted(tops - {package})) if f is not None]
    stamp = (entries, tuple((str(f), f.stat().st_size, f.stat().st_mtime_ns) for d in dirs for f in sorted(d.rglob("*.py"))))
    key = (package, entries)
    if _MODULES_CACHE.get(key, (None,))[0] != stamp:
        _MODULES_CACHE[key] = (stamp, _closure(package, root, entries, tops))
    return list(_MODULES_CACHE[key][1])


_MODULES_CACHE: dict[tuple, tuple[tuple, list[Path]]] = {}  # (package, entries) -> (the files' stamp, its modules)


def _closure(package: str, root: Path, entries: tuple[str, ...], tops: set[str]) -> list[Path]:
    seen: dict[str, Path] = {}
    todo = [package, *entries]
    while todo:
        mod = todo.pop()
        if mod in seen or mod.split(".")[0] not in tops:
            continue
        f = _module_file(mod)
        if f is None:
            continue
        seen[mod] = f
        parts = mod.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # importing a.b.c imports a and a.b
        todo += [m for m in _imports_of(f, mod, f.name == "__init__.py") if m.split(".")[0] in tops]
    return sorted({f for m, f in seen.items() if m.split(".")[0] == package and f.is_relative_to(root.resolve())})


def model_files(xml_file: str | os.PathLike | None = None) -> list[Path]:
    """The MJCF scene (default: the bundled ``assets/robotino/scene.xml``) and every file it names, also
    through its includes: ``<include file>`` relative to the including file's folder, assets (``file`` of
    a mesh, texture, hfield, skin) relative to the compiler's ``meshdir`` / ``texturedir`` / ``assetdir``,
    as MuJoCo resolves them."""
    import xml.etree.ElementTree as ET

    if xml_file is None:
        from robotino_env.assets_path import asset_path

        xml_file = asset_path("robotino", "scene.xml")
    top = Path(xml_file).resolve()
    found: list[Path] = []
    dirs = {"mesh": top.parent, "texture": top.parent, "hfield": top.parent, "skin": top.parent}
    todo = [top]
    while todo:
        f = todo.pop(0)
        if f in found:
            continue
        found.append(f)
        if not f.is_file():
            continue
        try:
            tree = ET.parse(f)
        except ET.ParseError:
            continue
        for comp in tree.iter("compiler"):
            for attr, kinds in (("assetdir", ("mesh", "texture", "hfield", "skin")), ("meshdir", ("mesh", "hfield", "skin")),
                                ("texturedir", ("texture",))):
                if comp.get(attr):
                    for k in kinds:
                        dirs[k] = top.parent / comp.get(attr)
        for el in tree.iter():
            name = el.get("file")
            if not name:
                continue
            if el.tag == "include":
                todo.append((f.parent / name).resolve())
            elif el.tag in dirs:
                found.append((dirs[el.tag] / name).resolve())
            else:
                found.append((top.parent / name).resolve())
        for el in tree.iter("texture"):  # a cube map's six files
            for attr in ("fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"):
                if el.get(attr):
                    found.append((dirs["texture"] / el.get(attr)).resolve())
    return list(dict.fromkeys(found))


def model_fingerprint(xml_file: str | os.PathLike | None = None) -> dict[str, Any]:
    """{"path": the scene, "files": how many, "sha256": over the scene and the files it names}."""
    files = model_files(xml_file)
    return {"path": str(files[0]), "files": len(files), "sha256": _hash_files(files[0].parent, files)}


#: the parts of a fingerprint that every run of one checkout shares (``libraries`` also holds what a run
#: adds of its own, e.g. SB3's version for PPO and DQN runs only): the code versions a report names
SHARED_PARTS = CODE_PACKAGES + ("model", "fingerprint")


def code_hashes(code: dict[str, dict[str, str]] | None, parts: Iterable[str] | None = None) -> dict[str, str | None]:
    """{part: SHA-256} of a fingerprint (a record's ``"code"``), without the paths: two checkouts of
    the same code have the same hashes. ``parts``: only those (e.g. :data:`SHARED_PARTS`)."""
    keep = None if parts is None else set(parts)
    return {k: v.get("sha256") for k, v in (code or {}).items() if keep is None or k in keep}


def code_versions(fingerprints: Iterable[dict[str, dict[str, str]] | None],
                  parts: Iterable[str] | None = SHARED_PARTS) -> list[dict[str, str | None]]:
    """The distinct code versions ({part: SHA-256}, sorted; by default of :data:`SHARED_PARTS`, so that
    runs of one checkout with learners of different libraries are one version) among fingerprints; a
    missing one is ``{}``."""
    parts = None if parts is None else tuple(parts)
    keys = {json.dumps(code_hashes(c, parts), sort_keys=True) for c in fingerprints}
    return [json.loads(k) for k in sorted(keys)]


def same_code(record: dict[str, Any], code: dict[str, dict[str, str]] | None = None, run: Run | None = None) -> bool:
    """Whether a record was made by the code, model and libraries of now (``code_fingerprint(run)``, or ``code``)."""
    code = code_fingerprint(run) if code is None else code
    return code_hashes(record.get("code")) == code_hashes(code)


def record_path(run: Run, out: Path) -> Path:
    return Path(out) / "runs" / f"{run.name}.json"


def load_record(run: Run, out: Path, code: dict[str, dict[str, str]] | None = None,
                data_only: Sequence[str] | None = None, check_config: bool = True,
                optional: Sequence[str] = ()) -> dict[str, Any] | None:
    """The run's record if it is complete: same config, same code, every file there; else None.

    A run class may add a check of its own files (``run.check(record, out) -> bool``, e.g. row counts).

    :param data_only: for reports from saved data (``--replot``): the roles of :meth:`Run.outputs` that
        must be there (e.g. the curve, not the models); the code may differ (the report names every
        code version its runs were made by). None: everything, and the same code (resume).
    :param check_config: False: a record of this name counts whatever its config (a replot shows the
        data as made; the caller says where the config differs from today's).
    :param optional: roles of :meth:`Run.outputs` that may be absent on a resume (config and code must
        still match): e.g. a comparison's model zips, for records copied or committed without them.
    """
    try:
        record = json.loads(record_path(run, out).read_text())
    except (OSError, ValueError):
        return None
    if not record.get("complete") or (check_config and record.get("config") != run.config()):
        return None
    if data_only is None and not same_code(record, code, run):
        return None
    runs = Path(out) / "runs"
    need = run.outputs() if data_only is None else {k: v for k, v in run.outputs().items() if k in data_only}
    need = {k: v for k, v in need.items() if k not in optional}
    if not all((runs / f).exists() for f in need.values()):
        return None
    check = getattr(run, "check", None)
    if check is not None and not check(record, Path(out)):
        return None
    return record


# ------------------------------------------------------------------------------------ progress
class ProgressBar:
    """A run's progress: a tqdm bar on screen line ``progress`` (process pool, inline), or counts sent
    to ``progress(done, total)`` (a Ray task: the driver draws the bar), or nothing (None)."""

    def __init__(self, total: int, desc: str, progress: int | Callable[[int, int], None] | None,
                 unit: str = "step") -> None:
        self.total, self.done, self.sent, self.bar, self.sink = int(total), 0, 0, None, None
        if callable(progress):
            self.sink = progress
            self.every = max(1, self.total // 50)
        elif progress is not None and progress is not False:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, position=int(progress), leave=False,
                            mininterval=1.0, disable=None)

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif self.sink is not None and self.done - self.sent >= self.every:
            self.sink(self.done, self.total)
            self.sent = self.done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.sink is not None:
            self.sink(self.done, self.total)


# ------------------------------------------------------------------------------------ executing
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
    for phase in phases:
        batch = [r for r in todo if getattr(r, "phase", 0) == phase]
        failed = {name for name, _ in failures}
        blocked = [r for r in batch if set(getattr(r, "depends_on", lambda: [])()) & failed]
        for r in blocked:
            failures.append((r.name, RuntimeError("a run it depends on failed")))
        batch = [r for r in batch if r not in blocked]
        t0 = time.perf_counter()
        if backend == "ray":
            _execute_ray(batch, out, jobs, address, progress, retries, runtime_env, failures, describe)
        else:
            _execute_pool(batch, out, jobs, progress, failures, describe)
        spent[f"phase{phase}"] = time.perf_counter() - t0
    if failures:
        raise SystemExit(f"{len(failures)} run(s) failed: {', '.join(n for n, _ in failures)}; the complete ones "
                         "are saved and are skipped on a rerun")
    return spent


def _reporter(failures: list, describe: Callable | None):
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


def _execute_pool(batch: list[Run], out: Path, jobs: int, progress: bool, failures: list,
                  describe: Callable | None) -> None:
    from tqdm.auto import tqdm

    report = _reporter(failures, describe)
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
        for r in batch:
            try:
                report(r, r.execute(out, 1 if progress else None), None)
            except Exception as err:  # keep the others; the failed one reruns next time
                report(r, None, err)
            except KeyboardInterrupt:
                overall.close()
                _interrupted(out, overall.n)
            overall.update(1)
    overall.close()


def _stop_pool(pool: ProcessPoolExecutor, pids) -> None:
    """Ctrl-C on the process pool: drop the queued runs, end the running ones (SIGTERM, then SIGKILL after
    5 s), without waiting for anything else. A second Ctrl-C meanwhile is ignored, so it cannot leave the
    driver hanging half-way; the runs' files are written atomically, their record last, so every record
    on disk stays valid and the ended runs simply rerun on a resume."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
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
        signal.signal(signal.SIGINT, previous)


def _running(pid: int) -> bool:
    """Whether a child process still runs (reaping it if it has ended)."""
    try:
        done, _ = os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:  # not our child, or reaped already
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
    return done == 0


def _interrupted(out: Path, finished: int) -> None:
    raise SystemExit(f"interrupted (Ctrl-C): {finished} run(s) of this phase finished and saved, the rest "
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
    write its port files and exits when that passes (ray-project/ray#65983; seen here at load average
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


def _execute_ray(batch: list[Run], out: Path, jobs: int, address: str | None, progress: bool, retries: int,
                 runtime_env: dict[str, Any] | None, failures: list, describe: Callable | None) -> None:
    try:
        import ray
    except ImportError as err:
        raise SystemExit('--backend ray needs Ray: pip install "robotino-esmc[cluster]" (or pip install ray)') from err
    from tqdm.auto import tqdm

    from benchmarks.common import atomic_write

    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True}
        if runtime_env:
            kw["runtime_env"] = runtime_env
        if address:
            ray.init(address=address, **kw)
        else:
            init_local_ray(jobs, **kw)
    report = _reporter(failures, describe)
    try:
        task = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(_ray_task)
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
