"""The comparison's learning runs: what each depends on, running it (learn, save a model at every
checkpoint, evaluate the frozen models), its files, and evaluating saved models again."""

from __future__ import annotations

import io
import json
import time
from dataclasses import asdict, dataclass
from hashlib import sha256
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import sweep
from benchmarks.baselines import (RandomAgent, StepMetrics, evaluate, load_hyperparams, make_env, make_sb3,
                                  online_metrics_callback)
from benchmarks.common import atomic_write, library_versions, write_json, write_text
from benchmarks.compare.config import (AGENTS, CSV_COLUMNS, ESMC_METRICS, EVAL_MODES, EVAL_SEED_OFFSET, METRICS,
                                       RUN_FORMAT, SB3_ALGOS, CompareArgs)


@dataclass(frozen=True)
class CompareRun:
    """One learning run: everything its result depends on.

    :param steps: the run's budget of env steps (all parallel envs counted); SB3's schedules stretch over it.
    :param eval_at: the steps at which the model is saved and, frozen, evaluated (the budget among them).
    :param hp_file: the hyperparameter file ("" = ``benchmarks/hyperparams/<agent>.yml``) and
        ``hp_text`` its text, read on the driver (so that a worker on another machine needs no copy); its
        values, not its path, are in the config.
    """

    env_id: str
    agent: str
    input: str
    hyperparams: str  # "zoo"/"default" for SB3, "paper" for the eSMC, "none" for random
    seed: int
    steps: int
    bin: int
    eval_at: tuple[int, ...]
    eval_episodes: int
    eval_steps: int
    history: int
    env_kwargs: str = "{}"  # JSON for gymnasium.make
    hp_file: str = ""
    hp_text: str = ""

    phase = 0

    @property
    def env_tag(self) -> str:
        kw = json.loads(self.env_kwargs)
        if not kw:
            return self.env_id
        return f"{self.env_id}-{sha256(json.dumps(kw, sort_keys=True).encode()).hexdigest()[:8]}"

    @property
    def name(self) -> str:
        return f"{self.env_tag}__{self.agent}__{self.input}__{self.hyperparams}__seed{self.seed}__{self.steps}"

    @property
    def group(self) -> tuple[str, str, str]:
        return self.agent, self.input, self.hyperparams

    @property
    def has_model(self) -> bool:
        return self.agent != "random"

    def model_file(self, step: int) -> str:
        return f"{self.name}.model{step}.zip"

    def outputs(self) -> dict[str, str]:
        files = {"csv": f"{self.name}.csv"}
        if self.has_model:
            files.update({f"model{c}": self.model_file(c) for c in self.eval_at})
        return files

    def agent_params(self) -> dict[str, Any]:
        if self.agent in SB3_ALGOS:
            return load_hyperparams(self.agent, self.hyperparams, self.env_id, file=self.hp_file or None,
                                    text=self.hp_text or None)
        if self.agent in ESMC_METRICS:
            from esmc_agent import ESMCConfig

            return ESMCConfig(metric=ESMC_METRICS[self.agent], seed=self.seed).to_dict()
        if self.agent == "mfec":
            from benchmarks.mfec import MFECConfig

            return MFECConfig(seed=self.seed).to_dict()
        return {}

    def config(self) -> dict[str, Any]:
        """The run's config as stored in its record (a run with another config is run again)."""
        cfg: dict[str, Any] = {k: v for k, v in asdict(self).items() if k not in ("hp_file", "hp_text")}
        cfg["env_kwargs"] = json.loads(self.env_kwargs)
        cfg["agent_params"] = self.agent_params()
        cfg["eval_seeds"] = self.eval_seeds()
        cfg["run_format"] = RUN_FORMAT
        return json.loads(json.dumps(cfg))

    def eval_seeds(self) -> list[int]:
        """Reset seeds of the evaluation episodes: no run learns on them (learning uses s and s + 1000 i)."""
        return [EVAL_SEED_OFFSET + 1000 * self.seed + e for e in range(self.eval_episodes)]

    def check(self, record: dict[str, Any], out: Path) -> bool:
        """The curve holds every bin."""
        with open(Path(out) / "runs" / self.outputs()["csv"]) as f:
            return sum(1 for _ in f) - 1 == self.steps // self.bin

    def model_xml(self) -> str | None:
        """The MJCF scene its env loads: a user's ``xml_file`` in ``env_kwargs``, or None for the bundled
        one (the resume fingerprint hashes it and the files it names)."""
        return json.loads(self.env_kwargs).get("xml_file")

    def libraries(self) -> tuple[tuple[str, str], ...]:
        """Libraries whose version changes this run's numbers beyond ``sweep.RESULT_LIBRARIES``: for SB3
        agents stable-baselines3 (exactly: a bug fix changes the learner) and torch (by feature release)."""
        return (("stable-baselines3", "exact"), ("torch", "minor")) if self.agent in SB3_ALGOS else ()

    def execute(self, out: Path, progress: int | Callable[[int, int], None] | None = None) -> dict[str, Any]:
        return run_one(self, out, progress)


def run_specs(args: CompareArgs, must_exist: bool = True) -> list[CompareRun]:
    """Every run of the comparison, seed by seed (a sweep cut short holds whole seeds).

    Per agent and seed: one run of the budget, evaluated at every checkpoint; with ``args.fitted``, SB3
    agents also get a run of each checkpoint's budget, whose schedules fit it (the eSMC and random have
    no schedules: their checkpoints of the long run are the same as runs of that budget).
    """
    budget = args.steps
    cps = checkpoints(args)
    hp_files = hyperparam_files(args.hyperparams, must_exist)
    hp_texts = {a: Path(f).read_text() for a, f in hp_files.items()}
    specs = []
    for seed in args.seed_list:
        for agent in args.agents:
            if agent in SB3_ALGOS:
                combos = [(inp, hp) for hp in args.hp_sets for inp in args.inputs]
            else:
                combos = [("plain", "none" if agent == "random" else "paper")]
            for inp, hp in combos:
                budgets = [(budget, tuple(cps))]
                if args.fitted and agent in SB3_ALGOS:
                    budgets += [(c, (c,)) for c in cps if c < budget]
                for steps, eval_at in budgets:
                    specs.append(CompareRun(args.env_id, agent, inp, hp, seed, steps, args.bin, eval_at,
                                            args.eval_episodes, args.eval_steps, args.history, args.env_kwargs,
                                            hp_files.get(agent, ""), hp_texts.get(agent, "")))
    return specs


def checkpoints(args: CompareArgs) -> list[int]:
    """The checkpoints clipped to the budget, with the budget."""
    return sorted({min(int(c), args.steps) for c in (*args.checkpoints, args.steps)})


def hyperparam_files(items: tuple[str, ...], must_exist: bool = True) -> dict[str, str]:
    """``ALGO=FILE`` or ``FILE`` (named ``ppo.yml``/``dqn.yml``) -> {algo: absolute path} (a file that is
    gone is left out with ``must_exist=False``: a replot takes the values from the records)."""
    out = {}
    for item in items:
        algo, _, path = item.partition("=") if "=" in item else (Path(item).stem, "", item)
        if algo not in SB3_ALGOS:
            raise ValueError(f"--hyperparams {item!r}: say which algorithm it is for, as ppo=FILE or dqn=FILE "
                             f"(or name the file ppo.yml / dqn.yml)")
        p = Path(path).expanduser().resolve()
        if not p.is_file():
            if not must_exist:
                continue
            raise ValueError(f"--hyperparams {item!r}: no such file {p}")
        out[algo] = str(p)
    return out


# ------------------------------------------------------------------------------------- one run
def _limit_threads() -> None:
    """One core per run: torch's intra-op pool to one thread (called before an SB3 model is built; the
    eSMC and random runs never import torch)."""
    import torch

    torch.set_num_threads(1)


def _warm_up(run: CompareRun) -> float:
    """One-off costs of the process, kept out of the run's wall time: torch and SB3's imports; the
    eSMC's compiled kernels (compiled, or loaded from numba's cache) by 50 steps of a throw-away agent."""
    t0 = time.perf_counter()
    if run.agent in SB3_ALGOS:
        _limit_threads()
        import stable_baselines3  # noqa: F401
    elif run.agent in ESMC_METRICS:
        from esmc_agent import ESMCAgent

        env = make_env(run.env_id, "plain", env_kwargs=json.loads(run.env_kwargs))
        ESMCAgent(env, metric=ESMC_METRICS[run.agent], seed=0).learn(50)
        env.close()
    return time.perf_counter() - t0


def run_one(run: CompareRun, out: Path | str, progress: int | Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Learn (saving the model at every ``eval_at`` step), evaluate the saved models frozen; write
    ``runs/<name>.csv``, the models, then ``runs/<name>.json`` (last); return the record.

    Wall time: ``warmup`` (imports, the eSMC's compile) apart; ``learn`` without the model saves.
    """
    if run.agent not in AGENTS:
        raise ValueError(f"unknown agent {run.agent!r}; choose from {', '.join(AGENTS)}")
    runs = Path(out) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    (runs / f"{run.name}.json").unlink(missing_ok=True)  # until the new record: not complete
    env_kwargs = json.loads(run.env_kwargs)
    warmup = _warm_up(run)
    bar = sweep.ProgressBar(run.steps, f"{run.agent} {run.input} {run.hyperparams} s{run.seed}", progress)
    save_s = 0.0
    t0 = time.perf_counter()
    metrics = StepMetrics(run.steps)
    n_envs = 1
    try:
        if run.agent in ESMC_METRICS:
            from esmc_agent import ESMCAgent

            agent = ESMCAgent(make_env(run.env_id, "plain", env_kwargs=env_kwargs), metric=ESMC_METRICS[run.agent],
                              seed=run.seed)
            count = [0]

            def on_step(a) -> None:
                nonlocal save_s
                count[0] += 1
                bar.update()
                if count[0] in run.eval_at:
                    ts = time.perf_counter()
                    atomic_write(runs / run.model_file(count[0]), lambda p: a.save(str(p)))
                    save_s += time.perf_counter() - ts

            agent.learn(run.steps, callback=on_step)  # resets the env with seed=run.seed first
            metrics = StepMetrics.from_esmc_log(agent.log.as_arrays())
            extra = {"esmc_memory_sizes": agent.memory_sizes().tolist()}
        elif run.agent == "mfec":
            from benchmarks.mfec import MFECAgent, MFECConfig

            agent = MFECAgent(make_env(run.env_id, "plain", env_kwargs=env_kwargs),
                              MFECConfig(**run.agent_params()))

            def on_mfec_step(obs, reward) -> None:
                nonlocal save_s
                metrics.add(obs, reward)
                bar.update()
                if metrics.n in run.eval_at:
                    ts = time.perf_counter()
                    atomic_write(runs / run.model_file(metrics.n), lambda p: agent.save(p))
                    save_s += time.perf_counter() - ts

            agent.learn(run.steps, callback=on_mfec_step)  # resets the env with seed=run.seed first
            extra = {"mfec_table_sizes": agent.table_sizes()}
        elif run.agent == "random":
            agent = RandomAgent(make_env(run.env_id, "plain", env_kwargs=env_kwargs), seed=run.seed)

            class _Counting(StepMetrics):
                def add_batch(self, obs, rewards) -> None:
                    super().add_batch(obs, rewards)
                    bar.update(len(rewards))

            metrics = _Counting(run.steps)
            agent.learn(run.steps, metrics)
            extra = {}
        else:
            from stable_baselines3.common.callbacks import BaseCallback, CallbackList

            params = run.agent_params()
            model, n_envs = make_sb3(run.agent, params, run.env_id, run.input, run.seed, run.history, env_kwargs)
            if run.steps % n_envs or any(c % n_envs for c in run.eval_at):
                raise ValueError(f"{run.name}: the budget and checkpoints must be multiples of {run.agent}'s "
                                 f"n_envs = {n_envs}")

            class Checkpoints(BaseCallback):
                def _on_step(self) -> bool:
                    nonlocal save_s
                    bar.update(n_envs)
                    if metrics.n in run.eval_at:
                        ts = time.perf_counter()
                        atomic_write(runs / run.model_file(metrics.n), lambda p: self.model.save(str(p)))
                        save_s += time.perf_counter() - ts
                    return True

            # the metrics first: at a checkpoint they have counted its step
            model.learn(run.steps, callback=CallbackList([online_metrics_callback(metrics), Checkpoints()]))
            extra = {"sb3_num_timesteps": int(model.num_timesteps)}
    finally:
        bar.close()
    if metrics.n != run.steps:
        raise RuntimeError(f"{run.name}: recorded {metrics.n} env steps, expected {run.steps}")
    t_learn = time.perf_counter() - t0 - save_s

    t1 = time.perf_counter()
    ev = {str(c): frozen_eval(run, c, runs) for c in run.eval_at}
    t_eval = time.perf_counter() - t1

    _write_csv(runs / run.outputs()["csv"], metrics.bins(run.bin))
    record = {
        "complete": True, "name": run.name, "config": run.config(), "code": sweep.code_fingerprint(run),
        "n_envs": n_envs, "eval": ev, "extra": extra,
        "wall_time_s": {"warmup": warmup, "learn": t_learn, "save": save_s, "eval": t_eval,
                        "total": t_learn + save_s + t_eval},
        "learn_steps_per_s": run.steps / t_learn, "versions": library_versions(),
        "files": run.outputs(),
    }
    write_json(runs / f"{run.name}.json", record)  # last: its presence marks the run complete
    return record


def _write_csv(path: Path, curve: dict[str, np.ndarray]) -> None:
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([curve[c] for c in CSV_COLUMNS]), delimiter=",",
               header=",".join(CSV_COLUMNS), comments="", fmt=["%d"] + ["%.6g"] * len(METRICS))
    write_text(path, buf.getvalue())


# ----------------------------------------------------------------------------- frozen evaluation
def _policy(run: CompareRun, step: int, runs: Path, mode: str):
    """The frozen policy of the model saved at ``step`` (loaded anew for each mode, so that one mode's
    draws never change the other's), as an SB3-shaped ``predict``."""
    seed = EVAL_SEED_OFFSET + run.seed
    if run.agent == "random":
        return RandomAgent(make_env(run.env_id, "plain", env_kwargs=json.loads(run.env_kwargs)), seed=seed).predict
    path = str(runs / run.model_file(step))
    if run.agent in ESMC_METRICS:
        from esmc_agent import ESMCAgent

        return ESMCAgent.load(path).predict  # its evaluation generator is saved with it
    if run.agent == "mfec":
        from benchmarks.mfec import MFECAgent

        return MFECAgent.load(path, seed=seed).predict  # epsilon-greedy draws of the stochastic mode
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.utils import set_random_seed

    _limit_threads()
    model = {"ppo": PPO, "dqn": DQN}[run.agent].load(path, device="cpu")
    set_random_seed(seed)  # torch's and numpy's draws of the stochastic policy
    model.action_space.seed(seed)
    return model.predict


def frozen_eval(run: CompareRun, step: int, runs: Path, episodes: int | None = None,
                steps: int | None = None) -> dict[str, Any]:
    """The model saved at ``step``, frozen, deterministic and stochastic, one episode per evaluation seed.

    :return: {mode: {utility, collision_rate, motor_current, episode_return, episodes, steps}, "seeds": [...]}.
    """
    episodes = run.eval_episodes if episodes is None else episodes
    steps = run.eval_steps if steps is None else steps
    seeds = [EVAL_SEED_OFFSET + 1000 * run.seed + e for e in range(episodes)]
    env = make_env(run.env_id, run.input, run.history, max_episode_steps=steps, env_kwargs=json.loads(run.env_kwargs))
    out: dict[str, Any] = {"seeds": seeds}
    for mode in EVAL_MODES:
        out[mode] = evaluate(_policy(run, step, runs, mode), env, seeds, deterministic=mode == "deterministic")
    env.close()
    return out


def evaluate_saved(args: CompareArgs, specs: list[CompareRun], out: Path, episodes: int | None = None,
                   steps: int | None = None) -> dict[str, Any]:
    """``--evaluate DIR``: evaluate every saved model of ``DIR`` again; with the stored settings the
    numbers must equal the records' (``matches``), with other ``episodes``/``steps`` they are new ones."""
    from tqdm.auto import tqdm

    code = sweep.code_fingerprint()
    results, same, differ, missing, other_code, no_models = {}, 0, [], [], [], []
    for run in tqdm(specs, desc="evaluate", unit="run", disable=not args.progress or None):
        record = sweep.load_record(run, out, data_only=tuple(run.outputs()))  # the models; any code
        if record is None:
            if sweep.load_record(run, out, data_only=("csv",), check_config=False) is not None:
                no_models.append(run.name)  # complete, its zips not kept (committed or copied without them)
            else:
                missing.append(run.name)
            continue
        if not sweep.same_code(record, run=run):
            other_code.append(run.name)
        results[run.name] = {}
        for c in run.eval_at:
            ev = frozen_eval(run, c, out / "runs", episodes, steps)
            results[run.name][str(c)] = ev
            if episodes in (None, run.eval_episodes) and steps in (None, run.eval_steps):
                stored = record["eval"][str(c)]
                if all(ev[m] == stored[m] for m in EVAL_MODES):
                    same += 1
                else:
                    differ.append(f"{run.name} @{c}")
    return {"evaluations": results, "matches_stored": same, "differ": differ, "missing": missing,
            "without_models": no_models, "made_by_other_code": other_code, "code_now": code,
            "episodes": episodes or args.eval_episodes, "steps_per_episode": steps or args.eval_steps}
