"""Command line: run what is not complete, then the summary, results.md and the figures."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchmarks import sweep
from benchmarks.common import read_csv, write_json, write_text
from benchmarks.compare.analysis import summarise
from benchmarks.compare.config import (AGENTS, ANALYSIS_FIELDS, HP_SETS, QUICK, SB3_ALGOS, CompareArgs,
                                       analysis_settings, from_settings)
from benchmarks.compare.figures import plot_curves, plot_profiles
from benchmarks.compare.report import print_table, results_markdown
from benchmarks.compare.runs import CompareRun, checkpoints, evaluate_saved, hyperparam_files, run_specs

SETTINGS_FILE = "sweep.json"
#: options that change the analysis; --replot takes them from sweep.json and refuses other values
_ANALYSIS_OPTIONS = {"steps", "seeds", "first_seed", "agents", "hp_sets", "inputs", "checkpoints", "window", "bin",
                     "threshold", "eval_episodes", "eval_steps", "bootstrap_reps", "env_id", "env_kwargs", "fitted",
                     "hyperparams"}


def parse_args(argv: list[str] | None = None) -> CompareArgs:
    import benchmarks.compare as pkg

    p = argparse.ArgumentParser(prog="python -m benchmarks.compare", description=pkg.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = CompareArgs()
    p.add_argument("--env", dest="env_id", metavar="ID",
                   help=f"the env (default {d.env_id}; RobotinoBox-v1: the first published comparison's, RobotinoBox-v0: the first release's drive)")
    p.add_argument("--env-kwargs", metavar="JSON", help='keywords for gymnasium.make, e.g. \'{"arena_size": [3.0, 1.8]}\'')
    p.add_argument("--agents", nargs="+", help=f"any of {', '.join(AGENTS)} (default: all)")
    p.add_argument("--steps", type=int, help=f"env steps per run (default {d.steps:,}; quick {QUICK['steps']})")
    p.add_argument("--seeds", type=int, help=f"seeds per agent (default {d.seeds}; quick {QUICK['seeds']})")
    p.add_argument("--first-seed", type=int, help="first seed (default 0)")
    p.add_argument("--jobs", type=int, help="runs at a time, one CPU each (default 1)")
    p.add_argument("--backend", choices=sweep.BACKENDS, help="process (default): a local process pool; ray: Ray tasks")
    p.add_argument("--address", help="--backend ray: the Ray cluster to join (auto, or ray://HOST:10001); default: "
                                     "a local Ray with --jobs CPUs")
    p.add_argument("--runtime-env", metavar="JSON", help="--backend ray: a Ray runtime_env, e.g. "
                                                         '\'{"working_dir": "."}\'')
    p.add_argument("--out", type=Path, help=f"output folder (default {d.out}; quick {QUICK['out']})")
    p.add_argument("--hp-sets", nargs="+", choices=HP_SETS, help="hyperparameter sets of ppo/dqn (default: both)")
    p.add_argument("--hyperparams", nargs="+", metavar="FILE",
                   help="hyperparameter files in the RL Zoo layout of benchmarks/hyperparams/, as ppo=FILE / "
                        "dqn=FILE, or files named ppo.yml / dqn.yml")
    p.add_argument("--inputs", nargs="+", choices=["plain", "stack"], help="for ppo/dqn (default: both)")
    p.add_argument("--checkpoints", nargs="+", type=int, help="env steps, besides the budget (default 1200 9600)")
    p.add_argument("--no-fitted", dest="fitted", action="store_const", const=False,
                   help="no SB3 runs of each checkpoint's budget (their checkpoints are then schedule-bound)")
    p.add_argument("--window", type=int, help=f"trailing window in env steps (default {d.window}; quick {QUICK['window']})")
    p.add_argument("--bin", type=int, help=f"env steps per saved curve point (default {d.bin}; quick {QUICK['bin']})")
    p.add_argument("--threshold", type=float, help=f"collision rate for the steps-to-threshold (default {d.threshold})")
    p.add_argument("--eval-episodes", type=int, help=f"frozen-evaluation episodes per checkpoint (default {d.eval_episodes})")
    p.add_argument("--eval-steps", type=int, help=f"steps per evaluation episode (default {d.eval_steps})")
    p.add_argument("--bootstrap-reps", type=int, help=f"bootstrap resamples (default {d.bootstrap_reps})")
    p.add_argument("--quick", action="store_true", help="smoke run: tiny budget, 2 seeds, 26 runs (measured on a shared 2-core "
                                                            "x86_64: 30-40 s with the eSMC's compiled kernels cached, "
                                                            "56 s on a first run, which compiles them)")
    p.add_argument("--replot", action="store_true",
                   help="tables and figures again from the saved runs, with the settings they were made with")
    p.add_argument("--evaluate", type=Path, metavar="DIR",
                   help="evaluate the saved models in DIR again (with --eval-episodes/--eval-steps: new numbers)")
    p.add_argument("--no-progress", dest="progress", action="store_const", const=False, help="no progress bars")
    p.add_argument("--models-optional", action="store_const", const=True,
                   help="resume: a run whose record and curve are complete (same config, same fingerprint: "
                        "esmc_agent/robotino_env code, MJCF scene files, libraries) counts as done without its model "
                        "zips, e.g. records committed or copied without them to go on with a sweep on another "
                        "machine; such a run keeps the frozen evaluations of its record, and --evaluate cannot "
                        "check them again")
    ns = vars(p.parse_args(argv))
    given = {k: v for k, v in ns.items() if v is not None and k not in ("quick", "replot", "evaluate")}
    if ns.get("agents"):
        agents = [a for item in ns["agents"] for a in item.split(",") if a]
        bad = [a for a in agents if a not in AGENTS]
        if bad:
            p.error(f"unknown agent(s) {', '.join(bad)}; choose from {', '.join(AGENTS)}")
        given["agents"] = tuple(dict.fromkeys(agents))
    for key in ("hp_sets", "inputs", "checkpoints", "hyperparams"):
        if key in given:
            given[key] = tuple(given[key])
    if given.get("hyperparams") and set(given["hyperparams"]) & set(HP_SETS):
        p.error("--hyperparams takes files (ppo=FILE, dqn=FILE); the sets zoo/default are chosen with --hp-sets")
    if "env_kwargs" in given:
        try:
            kw = json.loads(given["env_kwargs"])
        except ValueError as err:
            p.error(f"--env-kwargs is not JSON: {err}")
        if not isinstance(kw, dict):
            p.error("--env-kwargs must be a JSON object")
        given["env_kwargs"] = json.dumps(kw, sort_keys=True)
    if "runtime_env" in given:
        try:
            json.loads(given["runtime_env"])
        except ValueError as err:
            p.error(f"--runtime-env is not JSON: {err}")
    if ns["evaluate"] is not None or ns["replot"]:
        out = ns["evaluate"] if ns["evaluate"] is not None else (given.get("out") or (QUICK["out"] if ns["quick"] else d.out))
        settings = _load_settings(Path(out), p)
        base = from_settings(replace(d, out=Path(out)), settings)
        clash = {k: v for k, v in given.items() if k in _ANALYSIS_OPTIONS and k not in ("eval_episodes", "eval_steps")
                 and v != getattr(base, k)}
        if ns["replot"] and clash:
            p.error(f"--replot uses the settings stored with the runs in {out}/{SETTINGS_FILE} and never changes a "
                    f"number; these differ: {', '.join('--' + k.replace('_', '-') for k in clash)}. Analyse other "
                    "settings into a new --out")
        keep = {k: v for k, v in given.items() if k not in _ANALYSIS_OPTIONS}
        if ns["evaluate"] is not None:  # the runs stay the stored ones; the new episodes are evaluated
            keep.update({"reeval_episodes": given.get("eval_episodes"), "reeval_steps": given.get("eval_steps")})
            for k in ("reeval_episodes", "reeval_steps"):
                if keep[k] is not None and keep[k] < 1:
                    p.error(f"--eval-{k[len('reeval_'):]} must be at least 1")
        return replace(base, **keep, replot=ns["replot"], evaluate=ns["evaluate"])
    args = replace(d, **{**(QUICK if ns["quick"] else {}), **given}, quick=ns["quick"])
    for f in ("steps", "seeds", "jobs", "window", "bin", "eval_episodes", "eval_steps", "bootstrap_reps"):
        if getattr(args, f) < 1:
            p.error(f"--{f.replace('_', '-')} must be at least 1")
    if args.first_seed < 0:
        p.error("--first-seed must be at least 0")
    if any(c < 1 for c in args.checkpoints):
        p.error(f"--checkpoints are env steps and must be at least 1, got {' '.join(map(str, args.checkpoints))}")
    if not 0 < args.threshold < 1:
        p.error("--threshold must be a collision rate between 0 and 1")
    if args.steps % args.bin:
        p.error(f"--steps {args.steps} must be a multiple of --bin {args.bin}")
    if args.backend != "ray" and (args.address or args.runtime_env):
        p.error("--address and --runtime-env are for --backend ray")
    try:  # stored resolved, so that --replot and --evaluate work from any directory
        files = hyperparam_files(args.hyperparams)
    except ValueError as err:
        p.error(str(err))
    args = replace(args, hyperparams=tuple(f"{a}={f}" for a, f in files.items()))
    import gymnasium as gym

    import robotino_env  # noqa: F401  registers RobotinoBox-v0 to -v4

    if args.env_id not in gym.registry:
        p.error(f"--env {args.env_id!r} is not a registered Gymnasium env (RobotinoBox: {', '.join(robotino_env.ENV_IDS)})")
    try:
        gym.make(args.env_id, **args.env_kwargs_dict()).close()
    except Exception as err:  # a bad keyword or value: say so before any run starts
        p.error(f"--env-kwargs {args.env_kwargs} does not make {args.env_id}: {err}")
    for value in (min(args.window, args.steps), *checkpoints(args)):
        if value % args.bin:
            p.error(f"the window and the checkpoints (clipped to --steps) must be multiples of --bin {args.bin}, "
                    f"got {value}")
    from benchmarks.baselines import load_hyperparams, sb3_kwargs

    for agent in set(args.agents) & set(SB3_ALGOS):
        for hp in args.hp_sets:
            try:
                n_envs = sb3_kwargs(load_hyperparams(agent, hp, args.env_id, file=files.get(agent)))[1]
            except (ValueError, FileNotFoundError) as err:
                p.error(str(err))
            for value in (args.steps, *checkpoints(args)):
                if value % n_envs:
                    p.error(f"--steps and the checkpoints must be multiples of {agent}'s n_envs = {n_envs} "
                            f"({hp} hyperparams), got {value}")
    return args


def _load_settings(out: Path, p: argparse.ArgumentParser) -> dict[str, Any]:
    path = out / SETTINGS_FILE
    try:
        return json.loads(path.read_text())["settings"]
    except (OSError, ValueError, KeyError):
        p.error(f"no {SETTINGS_FILE} in {out}: it is written when a comparison runs there (runs made before it "
                "existed need a rerun)")
    raise AssertionError  # p.error exits


def _model_roles(run: CompareRun) -> list[str]:
    """The roles of a run's model zips among its outputs (``--models-optional``)."""
    return [k for k in run.outputs() if k.startswith("model")]


def load_records(specs: list[CompareRun], out: Path, data_only: bool = False,
                 models_optional: bool = False) -> dict[CompareRun, dict[str, Any]]:
    """The complete runs among ``specs``, each record with its curve under ``"curve"``.

    :param data_only: ``--replot``: runs with their record and curve count, whatever code made them,
        whatever config today's files would give them, and whether or not their models are there (the
        repository keeps the data, not the models); a warning says where code or config differ.
    :param models_optional: a resume's report: complete runs count without their model zips.
    """
    records, other_config, other_code = {}, [], []
    for run in specs:
        rec = sweep.load_record(run, out, data_only=("csv",) if data_only else None, check_config=not data_only,
                                optional=_model_roles(run) if models_optional else ())
        if rec is not None:
            rec["curve"] = read_csv(out / "runs" / run.outputs()["csv"])
            records[run] = rec
            if rec["config"] != run.config():
                other_config.append(run.name)
            if data_only and not sweep.same_code(rec, run=run):
                other_code.append(run.name)
    if data_only and other_config:
        print(f"WARNING: {len(other_config)} run(s) were made with another config than today's files give "
              f"(e.g. {other_config[0]}: hyperparameters or agent defaults changed since); shown as they were made")
    codes = sweep.code_versions(rec.get("code") for rec in records.values())
    if data_only and other_code:
        print(f"WARNING: the runs were made by {len(codes)} version(s) of esmc_agent/robotino_env and the model "
              f"files; {len(other_code)} of {len(records)} differ from what a run would use now in code, model "
              "files or result-changing library versions (see 'code' in runs/*.json; records from before "
              "fingerprint version 2 always do)")
    return records


def write_report(records: dict[CompareRun, dict[str, Any]], args: CompareArgs) -> dict[str, Any]:
    out = Path(args.out)
    summary = summarise(records, args)
    write_json(out / "summary.json", summary)
    write_json(out / "versions.json", summary["versions"])
    md = write_text(out / "results.md", results_markdown(summary))
    plot_curves(summary, out / "curves.png")
    figures = [out / "curves.png"]
    fitted = [h for h in summary["speed_horizons"] if h < summary["budget"]]
    if fitted:
        plot_curves(summary, out / "curves_fitted.png", horizon=fitted[-1])
        figures.append(out / "curves_fitted.png")
    plot_profiles(summary, out / "profile.png")
    print_table(summary)
    print(f"\nwrote {md}, {', '.join(map(str, figures))}, {out / 'profile.png'}, {out / 'summary.json'}, {out / 'runs'}/")
    return summary


def _describe(rec: dict[str, Any]) -> str:
    last = str(rec["config"]["steps"])
    ev = rec["eval"][last]["deterministic"]
    w = rec["wall_time_s"]
    return (f"{w['learn']:.1f} s learning (+{w['warmup']:.1f} warm-up, {w['eval']:.1f} eval), frozen utility "
            f"{ev['utility']:.3f}, collision {ev['collision_rate']:.3f}")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    out = Path(args.out)
    specs = run_specs(args, must_exist=not (args.replot or args.evaluate is not None))
    if args.evaluate is not None:
        res = evaluate_saved(args, specs, out, args.reeval_episodes, args.reeval_steps)
        name = f"evaluation-{res['episodes']}x{res['steps_per_episode']}.json"
        write_json(out / name, res)
        print(f"evaluated {len(res['evaluations'])} runs' saved models again into {out / name}; "
              f"{res['matches_stored']} checkpoint(s) equal the stored numbers, {len(res['differ'])} differ"
              + (f", {len(res['missing'])} run(s) incomplete" if res["missing"] else "")
              + (f", {len(res['without_models'])} complete run(s) without their model zips (not evaluated)"
                 if res["without_models"] else "")
              + (f"; {len(res['made_by_other_code'])} run(s) were made by other code than now"
                 if res["made_by_other_code"] else ""))
        return res
    if not args.replot:
        settings = analysis_settings(args)
        old = out / SETTINGS_FILE
        if old.exists():
            try:
                prev = json.loads(old.read_text()).get("settings", {})
            except ValueError:
                prev = {}
            differ = [k for k in ("window", "threshold", "bin", "env_id") if prev and prev.get(k) != settings[k]]
            if differ:
                what = ", ".join(f"--{k.replace('_id', '').replace('_', '-')} {prev.get(k)} there, {settings[k]} now"
                                 for k in differ)
                raise SystemExit(f"{out} holds a comparison made with other settings ({old}: {what}); give those "
                                 "to go on with it, or use another --out")
        write_json(old, {"settings": settings, "fields": list(ANALYSIS_FIELDS)})
        print(f"{len(specs)} runs of budgets {sorted({s.steps for s in specs})} in {out}")
        sweep.execute(specs, out, args.jobs, args.backend, args.address, args.progress,
                      runtime_env=json.loads(args.runtime_env) if args.runtime_env else None, describe=_describe,
                      optional=_model_roles if args.models_optional else None)
    records = load_records(specs, out, data_only=args.replot, models_optional=args.models_optional)
    if not records:
        raise SystemExit(f"no complete runs in {out / 'runs'}; run the comparison first")
    if len(records) < len(specs):
        print(f"note: {len(specs) - len(records)} of {len(specs)} runs are not complete; the report shows the rest")
    return write_report(records, args)
