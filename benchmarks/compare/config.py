"""What a comparison is made of: the agents, the metrics, the settings and their ``--quick`` values."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

AGENTS = ("esmc", "esmc-euclidean", "esmc-exact", "mfec", "ppo", "dqn", "random")
ESMC_METRICS = {"esmc": "correlation", "esmc-euclidean": "euclidean", "esmc-exact": "exact"}
SB3_ALGOS = ("ppo", "dqn")
#: agents without schedules: a checkpoint of a long run is the same as a run of that budget
SCHEDULE_FREE = tuple(ESMC_METRICS) + ("mfec", "random")
METRICS = ("collision_rate", "motor_current", "utility")
METRIC_LABELS = {"collision_rate": "collision rate", "motor_current": "motor current (A)", "utility": "utility"}
#: +1: higher is better; -1: lower is better (for the probability of improvement and the profiles)
METRIC_SIGN = {"collision_rate": -1, "motor_current": -1, "utility": +1}
CSV_COLUMNS = ("step",) + METRICS
EVAL_SEED_OFFSET = 1_000_000  # evaluation episodes reset with 1,000,000 + 1000 seed + episode
EVAL_MODES = ("deterministic", "stochastic")
#: bump when what a run does changes without a change of esmc_agent or robotino_env (reruns the runs)
RUN_FORMAT = 2
HP_SETS = ("zoo", "default")


@dataclass
class CompareArgs:
    agents: tuple[str, ...] = AGENTS
    steps: int = 50_000  # env steps per run (all parallel envs counted)
    seeds: int = 10
    first_seed: int = 0
    jobs: int = 1  # runs at a time (process pool), or the CPUs of a local Ray
    backend: str = "process"
    address: str | None = None  # Ray cluster to join
    runtime_env: str | None = None  # Ray runtime_env, JSON
    out: Path = Path("results/compare")
    hp_sets: tuple[str, ...] = HP_SETS  # for ppo and dqn
    hyperparams: tuple[str, ...] = ()  # ALGO=FILE or FILE named <algo>.yml: replaces the project's file
    inputs: tuple[str, ...] = ("plain", "stack")  # for ppo and dqn
    checkpoints: tuple[int, ...] = (1_200, 9_600)  # plus the budget; clipped to it
    window: int = 1_200  # trailing window of the checkpoint values and the thresholds, env steps
    bin: int = 100  # env steps per saved curve point
    threshold: float = 0.05  # collision rate to reach
    eval_episodes: int = 5
    eval_steps: int = 240  # 2 simulated minutes per episode
    history: int = 3  # ContextStack: H + 1 = 4 frames
    bootstrap_reps: int = 10_000
    env_id: str = "RobotinoBox-v2"  # the published comparison's; v4: the env's default; v1: the first published comparison's, v0: the first release's drive
    env_kwargs: str = "{}"  # JSON, passed to gymnasium.make
    fitted: bool = True  # SB3 runs of their own at each checkpoint budget (schedules fit the budget)
    progress: bool = True
    models_optional: bool = False  # resume: complete records without their model zips count as done
    quick: bool = False
    replot: bool = False
    evaluate: Path | None = None
    reeval_episodes: int | None = None  # --evaluate with other --eval-episodes / --eval-steps
    reeval_steps: int | None = None

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))

    def env_kwargs_dict(self) -> dict[str, Any]:
        return json.loads(self.env_kwargs)


#: what --quick changes (explicit options still win)
QUICK = {"steps": 200, "seeds": 2, "bin": 20, "window": 80, "checkpoints": (80,), "eval_episodes": 2,
         "eval_steps": 20, "hp_sets": ("zoo",), "bootstrap_reps": 1_000, "out": Path("results/compare-quick")}

#: settings of the analysis, stored with the runs in sweep.json: --replot reuses them
ANALYSIS_FIELDS = ("agents", "steps", "seeds", "first_seed", "hp_sets", "inputs", "checkpoints", "window", "bin",
                   "threshold", "eval_episodes", "eval_steps", "history", "bootstrap_reps", "env_id",
                   "env_kwargs", "fitted", "hyperparams")


def analysis_settings(args: CompareArgs) -> dict[str, Any]:
    d = asdict(args)
    return json.loads(json.dumps({k: d[k] for k in ANALYSIS_FIELDS}, default=str))


def from_settings(args: CompareArgs, settings: dict[str, Any]) -> CompareArgs:
    """``args`` with the stored analysis settings (lists back to tuples)."""
    names = {f.name for f in fields(CompareArgs)}
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in settings.items() if k in names}
    return CompareArgs(**{**asdict(args), **kw})
