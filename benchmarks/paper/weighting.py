"""When does the paper's weighting help? Correlation-weighted against Euclidean matching, one factor at a
time around a default cell (``python -m benchmarks.paper weighting``).

Every cell is the default cell (the env, RobotinoBox-v2 on its default floor unless ``--env`` and
``--surface`` say otherwise, with its default noise, the raw 16 channels and the agent's defaults
k = 10, W = 100, H = 3) with one thing changed (:func:`study`). The published studies are
RobotinoBox-v1's, every factor (``study()``, ``assets/data/weighting``), and RobotinoBox-v2's floor
factor (``assets/data/weighting-v2``). Per cell and seed, a correlation run and a
Euclidean run learn online for ``--minutes`` (80 by default) from the same seeded reset, so the two are
paired. Exact matching is left out: on any input with a continuous channel it never matches and runs
on the momentum heuristic alone (Fig. 4; ``--fig4-input all3`` is the cell where it can match).

The factors (:data:`FACTORS`):

- ``distractors``: 0, 2, 4, 8 appended channels of uniform [0, 1] noise, drawn anew every epoch
  (:class:`robotino_env.wrappers.DistractorChannels`): the whole range of a bounds-scaled channel.
- ``accel_vibration``: the accelerometer's noise sigma at 0.05 (default), 0.5 and 2 m/s^2, about
  0.005 / 0.05 / 0.2 g. A bracket, not a sourced level: we found no published vibration figure for
  the Robotino's omniwheels. It also reaches the utility, whose acceleration term reads the same
  channel, as it would on the robot.
- ``ir_noise``: 0, 10 % (default), 30 % relative sigma; ``current_noise``: 0, 0.02 A (default), 0.06 A.
- ``ir_levels``: IR1-IR9 at 3 and 10 levels (``QuantizeObservation``) against continuous (default).
- ``k`` 5, 10, 20; ``window`` (W) 25, 100, 400; ``history`` (H) 1, 2, 3.
- ``arena``: the default 1.5 x 0.9 m box and one of twice its area (each side x sqrt 2; the area the
  robot's centre can reach grows 2.6 times; from the middle no wall is then within IR range: the long walls
  are 0.46 m from the sensors, beyond the 0.41 m range, where in the default box they are 0.28 m away).
- ``drive``: the study's version against the one before (v1 against v0; v2 against v1; v3 against v2
  and v4 against v3, on the same floor).
- ``floor`` (RobotinoBox-v2 to -v4): the default cell on each of the recorded floors (gray and green
  carpet, brown, table top; :data:`robotino_env.drive.V2_SURFACES`), where the motor currents differ
  most: on the carpets a freely driving motor draws 1.0-1.1 A, on the table 0.3 A.

Measures (per run, from the env's utility terms): the collision rate (bumper epochs) and the mean motor
current, binned per simulated minute; the area under each curve over the first 10, 20 and 80 minutes
(the mean per epoch up to then); the first epoch from which the trailing 10-minute collision rate stays
at or below ``--level`` (0.05). Per cell: the paired difference correlation - Euclidean of each area
(mean over seeds, 95 % bootstrap interval over the pairs; negative: correlation better), the paired
probability of improvement (the share of seeds on which correlation has the lower area, ties half,
interval over the pairs: a seed fixes the start pose and the env's noise, so pairs are compared, not
runs across seeds), and the paired difference of the time to level (a run that never gets there
counts as the run's length).

Output in ``--out`` (default ``results/weighting``): ``runs/`` (per run a CSV of its epochs and a JSON
record with the per-minute bins; resumable, same layout as the paper's runs), ``weighting.json``,
``weighting.md``, ``weighting.png`` (the effect per factor level) and ``weighting_curves.png`` (the
cells with the largest effects).
"""

from __future__ import annotations

import ast
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import sweep
from benchmarks.common import library_versions, save_figure, write_json, write_text
from benchmarks.paper.config import STEPS_PER_MIN
from benchmarks.paper.runs import learn, write_csv

METRICS = ("correlation", "euclidean")
#: the env of the published study (``study()``, :data:`DEFAULT`, :data:`FACTORS`, ``assets/data/weighting``)
PUBLISHED_ENV = "RobotinoBox-v1"
#: the env a new study runs on unless ``--env`` says otherwise: the project's default
DEFAULT_ENV = "RobotinoBox-v2"
DEFAULT_ARENA = (1.5, 0.9)
HORIZONS_MIN = (10.0, 20.0, 80.0)  # areas under the curves up to these minutes
HEADLINE_MIN = 20.0  # the figure's effect: area of the collision curve over the first 20 minutes
LEVEL = 0.05  # collision-rate level of the time-to-level measure
LEVEL_WINDOW_MIN = 10.0


@dataclass(frozen=True)
class Cell:
    """What a cell changes from the default: env id and keyword arguments, input wrappers, agent knobs."""

    env_id: str = PUBLISHED_ENV
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    distractors: int = 0
    ir_levels: int | None = None
    agent: tuple[tuple[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"env_id": self.env_id, "env_kwargs": dict(self.env_kwargs), "distractors": self.distractors,
                "ir_levels": self.ir_levels, "agent": dict(self.agent)}


_SQRT2 = math.sqrt(2.0)
def floor_envs() -> tuple[str, ...]:
    """The versions with a floor (``surface=``: :data:`robotino_env.drive.SURFACE_DRIVES`), so with the
    floor factor (robotino_env is imported here, not with this module)."""
    from robotino_env.drive import SURFACE_DRIVES

    return tuple(f"RobotinoBox-{v}" for v in SURFACE_DRIVES)
#: the drive factor's other level: the version before the study's own (v0's: v1)
_OTHER_DRIVE = {"RobotinoBox-v4": "RobotinoBox-v3", "RobotinoBox-v3": "RobotinoBox-v2", "RobotinoBox-v2": "RobotinoBox-v1", "RobotinoBox-v1": "RobotinoBox-v0", "RobotinoBox-v0": "RobotinoBox-v1"}


def study(env_id: str = PUBLISHED_ENV, surface: str | None = None) -> tuple[Cell, dict[str, dict[str, Cell]]]:
    """The study's default cell and factors around ``env_id`` on ``surface`` (RobotinoBox-v2's, -v3's or -v4's
    floor, or None): every cell is the default cell with one thing changed; the drive factor sets the version
    before (:data:`_OTHER_DRIVE`, on its own floor). ``study()`` is the published RobotinoBox-v1 study."""
    floor = (("surface", surface),) if surface is not None else ()
    base = Cell(env_id=env_id, env_kwargs=floor)

    def cell(kwargs: tuple = (), **changes: Any) -> Cell:
        return Cell(env_id=env_id, env_kwargs=floor + kwargs, **changes)

    version = env_id.rsplit("-", 1)[-1]
    other = _OTHER_DRIVE.get(env_id, "RobotinoBox-v1")
    factors = {
        "distractors": {"0": base, **{str(n): cell(distractors=n) for n in (2, 4, 8)}},
        "accel_vibration": {"0.05 m/s^2": base, "0.5 m/s^2": cell((("accel_noise", 0.5),)),
                            "2 m/s^2": cell((("accel_noise", 2.0),))},
        "ir_noise": {"0": cell((("ir_noise", 0.0),)), "10 %": base, "30 %": cell((("ir_noise", 0.3),))},
        "current_noise": {"0": cell((("current_noise", 0.0),)), "0.02 A": base,
                          "0.06 A": cell((("current_noise", 0.06),))},
        "ir_levels": {"3": cell(ir_levels=3), "10": cell(ir_levels=10), "continuous": base},
        "k": {"5": cell(agent=(("k", 5),)), "10": base, "20": cell(agent=(("k", 20),))},
        "window": {"25": cell(agent=(("window", 25),)), "100": base, "400": cell(agent=(("window", 400),))},
        "history": {"1": cell(agent=(("history", 1),)), "2": cell(agent=(("history", 2),)), "3": base},
        "arena": {"1.5 x 0.9 m": base,
                  "2x area": cell((("arena_size", (round(1.5 * _SQRT2, 4), round(0.9 * _SQRT2, 4))),))},
        # the version before, on the same floor where it has floors (v3 -> v2), so that only the drive changes
        "drive": {version: base, other.rsplit("-", 1)[-1]: Cell(env_id=other, env_kwargs=floor if other in floor_envs() else ())},
    }
    if env_id in floor_envs():  # the floor factor: the same cell on each recorded floor
        from robotino_env.drive import V2_DEFAULT_SURFACE, V2_SURFACES

        own = surface or V2_DEFAULT_SURFACE
        factors["floor"] = {f: base if f == own else Cell(env_id=env_id, env_kwargs=(("surface", f),))
                            for f in V2_SURFACES}
    return base, factors


#: the published study's default cell and its factors, factor -> {level label: cell}; the default level of
#: every factor is the default cell itself
DEFAULT, FACTORS = study()
#: what --quick runs: the default cell and two others
QUICK_FACTORS = ("distractors", "ir_levels")
QUICK_LEVELS = {"distractors": ("0", "8"), "ir_levels": ("3", "continuous")}


def cell_key(cell: Cell, base: Cell = DEFAULT, factors: dict[str, dict[str, Cell]] | None = None) -> str:
    """A cell's name in run names: ``default``, or the one factor and level it changes (of the study
    whose default cell is ``base``; default: the published one)."""
    if cell == base:
        return "default"
    for factor, levels in (FACTORS if factors is None else factors).items():
        for label, c in levels.items():
            if c == cell:
                return f"{factor}={label.split()[0]}"
    raise ValueError(f"not a cell of the study: {cell}")


@dataclass(frozen=True)
class WeightingRun:
    """One agent (correlation or Euclidean) learning online in one cell from a seeded reset."""

    cell: Cell
    metric: str
    seed: int
    steps: int
    bins: int = field(default=STEPS_PER_MIN)  # epochs per bin of the saved curves (one simulated minute)
    key: str = ""  # the cell's name in its study (cell_key); empty: its name in the published study

    phase = 0

    @property
    def name(self) -> str:
        return f"weighting__{self.key or cell_key(self.cell)}__{self.metric}__seed{self.seed}__{self.steps}ep"

    def outputs(self) -> dict[str, str]:
        return {"csv": f"{self.name}.csv"}

    def check(self, record: dict[str, Any], out: Path) -> bool:
        """The CSV has every epoch, where it is there: a report from committed records needs only the JSON
        (``load_record(data_only=())``); resume asks for the CSV before this check."""
        path = Path(out) / "runs" / f"{self.name}.csv"
        if not path.exists():
            return True
        with open(path) as fh:
            return sum(1 for _ in fh) - 1 == self.steps

    def config(self) -> dict[str, Any]:
        from esmc_agent import ESMCConfig

        agent = ESMCConfig(metric=self.metric, seed=self.seed, **dict(self.cell.agent)).to_dict()
        cfg = {"kind": "weighting", "cell": self.cell.to_dict(), "metric": self.metric, "seed": self.seed,
               "steps": self.steps, "bin_epochs": self.bins, "agent": agent,
               "distractor_distribution": "uniform" if self.cell.distractors else None}
        return _plain(cfg)

    def model_xml(self) -> str | None:
        """The MJCF scene of the cell's env (None: the bundled one), for the resume fingerprint."""
        return dict(self.cell.env_kwargs).get("xml_file")

    def execute(self, out: Path, progress: int | Callable[[int, int], None] | None = None) -> dict[str, Any]:
        return run_weighting(self, Path(out), progress)


def _plain(x: Any) -> Any:
    """Tuples as lists, recursively (the config as it reads back from JSON)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def make_env(cell: Cell, max_episode_steps: int):
    import gymnasium as gym

    import robotino_env  # noqa: F401  (registers the ids in a spawned worker)
    from robotino_env.wrappers import DistractorChannels, QuantizeObservation

    env = gym.make(cell.env_id, max_episode_steps=max_episode_steps, **dict(cell.env_kwargs))
    if cell.ir_levels is not None:
        env = QuantizeObservation(env, levels=cell.ir_levels)
    if cell.distractors:
        env = DistractorChannels(env, cell.distractors)
    return env


def run_weighting(run: WeightingRun, out: Path, progress: int | Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Learn; write the per-epoch CSV, then the JSON record with the per-minute bins (last: marks it complete)."""
    from esmc_agent import ESMCAgent

    t0 = time.perf_counter()
    env = make_env(run.cell, run.steps)
    agent = ESMCAgent(env, metric=run.metric, seed=run.seed, **dict(run.cell.agent))
    learn(agent, run.steps, run.name, progress)
    wall = time.perf_counter() - t0
    env.close()
    log = agent.log.as_arrays()
    q = per_epoch(log)
    d = Path(out) / "runs"
    write_csv(d / f"{run.name}.csv", {"epoch": np.arange(run.steps), "action": log["action"], "utility": log["utility"],
                                      "collision": q["collision"], "motor_current": q["motor_current"],
                                      "n_similar": log["n_similar"]}, ("epoch", "action", "collision", "n_similar"))
    n = run.steps // run.bins
    record = {"complete": True, "name": run.name, "config": run.config(), "versions": library_versions(),
              "code": sweep.code_fingerprint(run), "wall_time_s": wall, "epochs_per_s": run.steps / wall,
              "bins": {k: v[: n * run.bins].reshape(n, run.bins).mean(axis=1).tolist() for k, v in q.items()},
              "files": {"csv": f"{run.name}.csv"}}
    write_json(d / f"{run.name}.json", record)
    return record


def per_epoch(log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Collision (bumper epoch) and the mean motor current of M1-M3 from the utility terms (as in the figures)."""
    return {"collision": (-np.asarray(log["utility_terms.bumper"]) >= 0.5).astype(np.float64),
            "motor_current": -np.asarray(log["utility_terms.motor_avg"], dtype=np.float64) / (0.2 * 3.0)}


# ------------------------------------------------------------------------------------------ plan
@dataclass
class WeightingArgs:
    seeds: int = 10
    first_seed: int = 0
    minutes: float = 80.0
    factors: tuple[str, ...] | None = None  # None: every factor of the env's study
    level: float = LEVEL
    out: Path = Path("results/weighting")
    quick: bool = False
    env_id: str = DEFAULT_ENV
    surface: str | None = None  # the floor of RobotinoBox-v2, -v3 or -v4 (None: its default, brown)

    def __post_init__(self) -> None:
        own = self.study[1]
        if self.factors is None:
            self.factors = tuple(own)
        unknown = [f for f in self.factors if f not in own]
        if unknown:
            raise ValueError(f"{self.env_id} has no factor {', '.join(unknown)}; its factors: {', '.join(own)}")

    @property
    def study(self) -> tuple[Cell, dict[str, dict[str, Cell]]]:
        return study(self.env_id, self.surface)

    @property
    def steps(self) -> int:
        return int(round(self.minutes * STEPS_PER_MIN))

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))


QUICK = {"seeds": 2, "minutes": 1.0, "factors": QUICK_FACTORS, "out": Path("results/weighting-quick")}


def levels_of(factor: str, args: WeightingArgs) -> dict[str, Cell]:
    base, factors = args.study
    levels = factors[factor]
    if args.quick:
        first_other = next(k for k, v in levels.items() if v != base)
        default_level = next(k for k, v in levels.items() if v == base)
        keep = QUICK_LEVELS.get(factor, (default_level, first_other))
        return {k: v for k, v in levels.items() if k in keep}
    return levels


def plan(args: WeightingArgs) -> list[WeightingRun]:
    """Every run the chosen factors need, each cell once (the default cell is shared), seed-major."""
    bins = STEPS_PER_MIN if args.steps >= 10 * STEPS_PER_MIN else max(1, args.steps // 8)
    base, factors = args.study
    cells = list(dict.fromkeys(c for f in args.factors for c in levels_of(f, args).values()))
    return [WeightingRun(c, m, s, args.steps, bins, cell_key(c, base, factors))
            for s in args.seed_list for c in cells for m in METRICS]


# -------------------------------------------------------------------------------------- analysis
def _horizon_bins(run: WeightingRun, minutes: float) -> int | None:
    n = int(round(minutes * STEPS_PER_MIN / run.bins))
    return n if 1 <= n <= run.steps // run.bins else None


def analyse(args: WeightingArgs, reps: int = 10_000) -> dict[str, Any]:
    """Per factor level: each metric's areas and time to level over seeds, and the paired effects."""
    from benchmarks import stats

    runs = plan(args)
    records = {r.name: sweep.load_record(r, args.out, data_only=()) for r in runs}
    missing = [n for n, rec in records.items() if rec is None]
    if missing:
        raise FileNotFoundError(f"{len(missing)} runs have no complete record in {args.out / 'runs'} "
                                f"(first: {missing[0]}); run them first (without --replot)")
    bins = runs[0].bins
    covered = (args.steps // bins) * bins / STEPS_PER_MIN  # whole bins only
    horizons = [h for h in HORIZONS_MIN if _horizon_bins(runs[0], h)] or [covered]
    window_bins = max(1, int(round(LEVEL_WINDOW_MIN * STEPS_PER_MIN / bins)))
    window_bins = min(window_bins, args.steps // bins)
    base, factors = args.study
    result: dict[str, Any] = {"env_id": args.env_id, "surface": args.surface, "factors": {}, "horizons_min": horizons,
                              "level": args.level,
                              "level_window_min": window_bins * bins / STEPS_PER_MIN, "seeds": args.seed_list,
                              "minutes": args.minutes, "bin_epochs": bins, "codes": _codes(records)}
    for factor in args.factors:
        out_levels = {}
        for label, cell in levels_of(factor, args).items():
            per_metric: dict[str, Any] = {}
            for m in METRICS:
                rs = [WeightingRun(cell, m, s, args.steps, bins, cell_key(cell, base, factors)) for s in args.seed_list]
                curves = {q: np.array([records[r.name]["bins"][q] for r in rs]) for q in ("collision", "motor_current")}
                areas = {q: {f"{h:g}": stats.area_under_curve(c, _horizon_bins(rs[0], h) or c.shape[1]).tolist()
                             for h in horizons} for q, c in curves.items()}
                ends = (np.arange(curves["collision"].shape[1]) + 1) * bins
                reach = [stats.sustained_threshold(ends, c, window_bins, args.level, args.steps)
                         for c in curves["collision"]]
                per_metric[m] = {"areas": areas, "time_to_level_epochs": [int(t) for t, _ in reach],
                                 "reached_level": [bool(ok) for _, ok in reach],
                                 "curves": {q: c.mean(axis=0).tolist() for q, c in curves.items()},
                                 "curves_per_seed": {"collision": curves["collision"].tolist()},
                                 "wall_time_s": [records[r.name]["wall_time_s"] for r in rs]}
            effects = {}
            for q in ("collision", "motor_current"):
                for h in horizons:
                    x = np.array(per_metric["correlation"]["areas"][q][f"{h:g}"])
                    y = np.array(per_metric["euclidean"]["areas"][q][f"{h:g}"])
                    mean, lo, hi = stats.paired_difference(x, y, reps=reps)
                    p, plo, phi = stats.paired_probability_of_improvement(-x, -y, reps=reps)
                    effects[f"{q}_auc{h:g}"] = {"difference": mean, "low": lo, "high": hi,
                                                "p_improvement": p, "p_low": plo, "p_high": phi,
                                                "seeds_correlation_lower": int(np.sum(x < y)), "seeds": int(x.size)}
            tx = np.array(per_metric["correlation"]["time_to_level_epochs"], dtype=np.float64)
            ty = np.array(per_metric["euclidean"]["time_to_level_epochs"], dtype=np.float64)
            mean, lo, hi = stats.paired_difference(tx, ty, reps=reps)
            p, plo, phi = stats.paired_probability_of_improvement(-tx, -ty, reps=reps)
            effects["time_to_level"] = {"difference": mean, "low": lo, "high": hi,
                                        "p_improvement": p, "p_low": plo, "p_high": phi,
                                        "seeds_correlation_lower": int(np.sum(tx < ty)), "seeds": int(tx.size)}
            out_levels[label] = {"cell": cell_key(cell, base, factors), "metrics": per_metric, "effects": effects,
                                 "default": cell == base}
        result["factors"][factor] = out_levels
    return result


def _codes(records: dict[str, dict[str, Any] | None]) -> list[dict[str, str]]:
    return sweep.code_versions(rec.get("code") for rec in records.values() if rec)


def headline_key(result: dict[str, Any]) -> str:
    h = HEADLINE_MIN if HEADLINE_MIN in result["horizons_min"] else result["horizons_min"][0]
    return f"collision_auc{h:g}"


def _fmt(e: dict[str, Any], f: str = ".4f") -> str:
    return f"{e['difference']:+{f}} [{e['low']:+{f}}, {e['high']:+{f}}]"


def report(result: dict[str, Any]) -> str:
    """weighting.md: per factor level, each metric's collision area, the paired effects and P(improvement)."""
    key = headline_key(result)
    h = key.split("auc")[1]
    hs = result["horizons_min"]
    lines = ["# When does the weighting help? Correlation against Euclidean matching", "",
             f"{len(result['seeds'])} seeds per cell, {result['minutes']:g} simulated minutes per run. Areas: mean "
             f"collision rate (or current, A) per epoch over the first N minutes. Effect: correlation - Euclidean, "
             f"paired by seed, mean [95 % bootstrap interval; one task, so the plain percentile bootstrap over the "
             f"{len(result['seeds'])} pairs, whose intervals tend to be narrow]; negative = correlation better. Paired "
             f"win rate: the share of seeds on which correlation has the lower area, ties half [95 % interval over the "
             f"pairs]; a paired statistic, not rliable's (unpaired) probability of improvement. Time to level: first "
             f"epoch from which the trailing {result['level_window_min']:g}-minute collision rate stays at or below "
             f"{result['level']:g}; per metric the seeds that got there (reached/seeds) first, then the mean over "
             f"seeds with a run that never gets there counted as its length, censored: where any did not (marked "
             f"+) the mean is a lower bound; and its paired effect and win rate.", "",
             ]
    header = (["factor", "level", f"collision, first {h} min: corr / Eucl", "effect", "paired win rate (corr lower)"]
              + [f"effect, collision {x:g} min" for x in hs if f"{x:g}" != h]
              + [f"effect, current {h} min", "time to level: corr / Eucl",
                 "effect, time to level; paired win rate (corr sooner)"])
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for factor, levels in result["factors"].items():
        for label, v in levels.items():
            m, e = v["metrics"], v["effects"]
            ttl = [f"{sum(m[name]['reached_level'])}/{len(m[name]['reached_level'])}: "
                   f"{np.mean(m[name]['time_to_level_epochs']):.0f}"
                   + ("+" if not all(m[name]["reached_level"]) else "") for name in METRICS]
            row = [factor, label + (" (default)" if v["default"] else ""),
                   f"{np.mean(m['correlation']['areas']['collision'][h]):.4f} / "
                   f"{np.mean(m['euclidean']['areas']['collision'][h]):.4f}",
                   _fmt(e[key]), f"{e[key]['p_improvement']:.2f} [{e[key]['p_low']:.2f}, {e[key]['p_high']:.2f}]"]
            row += [_fmt(e[f"collision_auc{x:g}"]) for x in hs if f"{x:g}" != h]
            row += [_fmt(e[f"motor_current_auc{h}"]), " / ".join(ttl),
                    f"{_fmt(e['time_to_level'], '.0f')}; {e['time_to_level']['p_improvement']:.2f}"]
            lines.append("| " + " | ".join(row) + " |")
    lines += ["", f"Code: {len(result['codes'])} version(s) of esmc_agent/robotino_env made these runs."]
    return "\n".join(lines) + "\n"


def floor_table(result: dict[str, Any]) -> str:
    """The floor factor (RobotinoBox-v2 to -v4) as a Markdown table: per floor the mean motor current and collision
    rate over the whole run of each metric (the load the floor puts on the currents), the paired effects
    on the collision area over the first 20 minutes and the whole run and on the current, the paired win
    rate over the whole run, and the seeds that reached the time-to-level measure."""
    levels = result["factors"]["floor"]
    whole = f"{result['horizons_min'][-1]:g}"
    early = f"{HEADLINE_MIN:g}" if HEADLINE_MIN in result["horizons_min"] else whole
    header = ["floor", f"current (A), first {whole} min: corr / Eucl", f"collision, first {whole} min: corr / Eucl",
              f"effect, collision {early} min", f"effect, collision {whole} min",
              f"paired win rate, collision {whole} min", f"effect, current {whole} min (A)",
              "reached a sustained collision rate of "f"{result['level']:g}: corr / Eucl"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for label, v in levels.items():
        m, e = v["metrics"], v["effects"]

        def both(q: str) -> str:
            return " / ".join(f"{np.mean(m[name]['areas'][q][whole]):.4f}" for name in METRICS)

        w = e[f"collision_auc{whole}"]
        reached = " / ".join(f"{sum(m[name]['reached_level'])}/{len(m[name]['reached_level'])}" for name in METRICS)
        lines.append("| " + " | ".join([label + (" (default)" if v["default"] else ""), both("motor_current"),
                                        both("collision"), _fmt(e[f"collision_auc{early}"]), _fmt(w),
                                        f"{w['p_improvement']:.2f} [{w['p_low']:.2f}, {w['p_high']:.2f}]",
                                        _fmt(e[f"motor_current_auc{whole}"]), reached]) + " |")
    return "\n".join(lines) + "\n"


def factor_table(studies: list[tuple[str, dict[str, Any]]], factor: str) -> str:
    """One factor's rows of :func:`report` from several studies (e.g. the same factor on two floors), as
    one Markdown table whose first column names each row's study."""
    header, rows = None, []
    for name, result in studies:
        lines = [line for line in report({**result, "factors": {factor: result["factors"][factor]}}).splitlines()
                 if line.startswith("|")]
        header = header or lines[:2]
        rows += ["| " + name + " |" + line.split("|", 2)[2] for line in lines[2:]]
    assert header is not None, "no studies"
    return "\n".join(["| study" + header[0][len("| factor"):], header[1], *rows]) + "\n"


def plot_effects(result: dict[str, Any], path: Path) -> Path:
    """One row per factor level: the headline effect with its interval; the default level marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = headline_key(result)
    rows = [(f, label, v) for f, levels in result["factors"].items() for label, v in levels.items() if not v["default"]]
    default = next((label, v) for levels in result["factors"].values() for label, v in levels.items() if v["default"])
    env_id = result.get("env_id", PUBLISHED_ENV)
    floor = result.get("surface")
    if not floor and "floor" in result["factors"]:  # the floor the default cell drives on
        floor = next(label for label, v in result["factors"]["floor"].items() if v["default"])
    version = env_id.rsplit("-", 1)[-1] + (f" {floor}" if floor else "")
    rows.insert(0, ("default", f"{version}, raw input, k 10, W 100, H 3", default[1]))  # once, at the top
    fig, ax = plt.subplots(figsize=(7.5, 0.32 * len(rows) + 1.6))
    y = np.arange(len(rows))[::-1]
    for yi, (f, label, v) in zip(y, rows):
        e = v["effects"][key]
        color = "tab:gray" if v["default"] else ("tab:green" if e["high"] < 0 else "tab:red" if e["low"] > 0
                                                 else "tab:blue")
        ax.errorbar(e["difference"], yi, xerr=[[e["difference"] - e["low"]], [e["high"] - e["difference"]]],
                    fmt="o", color=color, capsize=3)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, [f"{f}: {label}" for f, label, v in rows], fontsize=8)
    ax.set_xlabel(f"collision-rate area, first {key.split('auc')[1]} min: correlation - Euclidean "
                  "(negative: correlation better)", fontsize=8)
    ax.set_title(f"When does the weighting help? {len(result['seeds'])} paired seeds per cell, 95 % intervals",
                 fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def curve_points(curve: Any, bin_minutes: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A per-bin curve as plotted: (the minute each point ends at, its mean, minutes per point). 5-minute
    means where the curve covers 50 minutes or more (one-minute bins are too noisy to read at 10 seeds;
    a partial last group is left out), else the bins themselves."""
    c = np.asarray(curve, dtype=np.float64)
    group = int(round(5.0 / bin_minutes)) if c.size * bin_minutes >= 50.0 else 1
    c = c[: c.size // group * group].reshape(-1, group).mean(axis=1)
    return (np.arange(c.size) + 1) * group * bin_minutes, c, group * bin_minutes


def plot_curves(result: dict[str, Any], path: Path, n: int = 4) -> Path:
    """Collision rate of both metrics (mean over seeds) in the default cell and the ``n - 1`` cells with the
    largest absolute headline effect (:func:`curve_points`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = headline_key(result)
    rows = [(f, label, v) for f, levels in result["factors"].items() for label, v in levels.items()]
    default = next(r for r in rows if r[2]["default"])
    others = sorted((r for r in rows if not r[2]["default"]), key=lambda r: -abs(r[2]["effects"][key]["difference"]))
    chosen = [default] + others[: n - 1]
    from benchmarks.paper.analysis import band

    fig, axes = plt.subplots(1, len(chosen), figsize=(3.2 * len(chosen), 3.0), sharey=True, squeeze=False)
    minutes = result["bin_epochs"] / STEPS_PER_MIN
    for ax, (f, label, v) in zip(axes[0], chosen):
        for m, color in zip(METRICS, ("tab:blue", "tab:orange")):
            x, y, per_point = curve_points(v["metrics"][m]["curves"]["collision"], minutes)
            ax.plot(x, y, color=color, label=m, marker=".")
            seeds = v["metrics"][m].get("curves_per_seed", {}).get("collision")
            if seeds is not None and len(seeds) > 1:  # 95 % t-interval over seeds of the same points
                b = band(np.array([curve_points(c, minutes)[1] for c in seeds]))
                ax.fill_between(x, np.clip(b["low"], 0, 1), np.clip(b["high"], 0, 1), color=color, alpha=0.18, lw=0)
        ax.set_title("default" if v["default"] else f"{f}: {label}", fontsize=9)
        ax.set_xlabel("simulated minutes", fontsize=8)
    axes[0][0].set_ylabel(f"collision rate, {per_point:g}-minute means", fontsize=8)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"mean over {len(result['seeds'])} seeds, band 95 % t-interval", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def record_cell(record: dict[str, Any]) -> dict[str, Any]:
    """The cell of a weighting run record (its ``config["cell"]``; a record's config may be stored as
    the repr of a dict, which is read as a Python literal, never evaluated)."""
    config = record["config"]
    return (ast.literal_eval(config) if isinstance(config, str) else config)["cell"]


def stored_settings(out: Path) -> dict[str, Any]:
    """What a folder's ``weighting.json`` says its study was (env, floor, factors, seeds, minutes, level),
    for ``--replot``; ``{}`` where there is none. A record older than the env field was made on the
    published study's env, which its default cell's run record confirms."""
    out = Path(out)
    try:
        stored = json.loads((out / "weighting.json").read_text())
    except (OSError, ValueError):
        return {}
    config = stored.get("config") or {}
    got = {k: config[k] for k in ("seeds", "first_seed", "minutes", "level", "quick") if config.get(k) is not None}
    if config.get("factors"):
        got["factors"] = tuple(config["factors"])
    env_id = config.get("env_id") or stored.get("env_id")
    if env_id is None:
        for path in sorted((out / "runs").glob("weighting__default__*.json"))[:1]:
            env_id = record_cell(json.loads(path.read_text()))["env_id"]
    got["env_id"] = env_id or PUBLISHED_ENV
    surface = config.get("surface", stored.get("surface"))
    if surface is not None:
        got["surface"] = surface
    return got


def write_outputs(args: WeightingArgs, result: dict[str, Any]) -> list[Path]:
    out = Path(args.out)
    payload = {**result, "config": {k: str(v) if isinstance(v, Path) else v for k, v in asdict(args).items()},
               "versions": library_versions()}
    return [write_json(out / "weighting.json", payload), write_text(out / "weighting.md", report(result)),
            plot_effects(result, out / "weighting.png"), plot_curves(result, out / "weighting_curves.png")]


def main(args: WeightingArgs, jobs: int = 1, progress: bool = True, backend: str = "process", address: str | None = None,
         runtime_env: dict[str, Any] | None = None, replot: bool = False) -> dict[str, Any]:
    timing = {}
    if not replot:
        stored = stored_settings(args.out)  # run names carry no env: never rerun another study's cells in place
        if stored and (stored["env_id"], stored.get("surface")) != (args.env_id, args.surface):
            raise SystemExit(f"{args.out} holds the study of --env {stored['env_id']}"
                             + (f" --surface {stored['surface']}" if stored.get("surface") else "")
                             + f" --out {args.out}: give those to go on with it, or use another --out")
        runs = plan(args)
        t0 = time.perf_counter()
        sweep.execute(runs, Path(args.out), jobs, backend, address, progress, runtime_env=runtime_env,
                      describe=lambda rec: f"{rec['wall_time_s']:.1f} s ({rec['epochs_per_s']:.0f} epochs/s)")
        timing["runs_s"] = time.perf_counter() - t0
    result = analyse(args)
    result["timing"] = timing
    paths = write_outputs(args, result)
    key = headline_key(result)
    for factor, levels in result["factors"].items():
        for label, v in levels.items():
            e = v["effects"][key]
            print(f"{factor:16s} {label:14s} {key}: {_fmt(e)}  paired win rate {e['p_improvement']:.2f}")
    if timing:
        print(f"runs: {timing['runs_s']:.1f} s")
    print("wrote", ", ".join(str(p) for p in paths))
    return result


__all__ = ["FACTORS", "WeightingArgs", "WeightingRun", "analyse", "main", "plan"]
