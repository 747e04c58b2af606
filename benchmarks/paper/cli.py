"""Command line: run what the chosen figures need, then per figure its data, PNG and summary, then the claims."""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, replace
from pathlib import Path
from collections.abc import Sequence
from typing import Any

from benchmarks import sweep
from benchmarks.common import library_versions, write_json, write_text
from benchmarks.paper import experiments as E
from benchmarks.paper.config import FIGURES, QUICK, STEPS_PER_MIN, PaperArgs
from benchmarks.paper.figures import PLOT
from benchmarks.paper.runs import FailureRun, execute, load_record


def parse_args(argv: list[str] | None = None) -> PaperArgs:
    import benchmarks.paper as pkg

    p = argparse.ArgumentParser(prog="python -m benchmarks.paper", description=pkg.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = PaperArgs()
    p.add_argument("figure", nargs="+", choices=FIGURES + ("all",),
                   help="which figure(s); all = fig3 ... fig7 (and see: python -m benchmarks.paper weighting --help)")
    p.add_argument("--seeds", type=int, help=f"seeds per condition (default {d.seeds}; quick {QUICK['seeds']})")
    p.add_argument("--first-seed", type=int, help="first seed (default 0)")
    p.add_argument("--minutes", type=float,
                   help=f"simulated minutes of learning per run (default {d.minutes:g}; quick {QUICK['minutes']:g}); "
                        f"Fig. 7 trains this long, then {d.after_min:g} more minutes "
                        f"(IR1 fails from minute {d.fail_start_min:g} to {d.fail_end_min:g} of those)")
    p.add_argument("--fig4-input", choices=["raw", "all3"],
                   help="Fig. 4's input: raw (default) or all3 = every channel at 3 levels, where exact "
                        "matching can match (written as fig4_all3.*)")
    p.add_argument("--jobs", type=int, help="runs at a time, one core each (default 1)")
    p.add_argument("--backend", choices=sweep.BACKENDS, help="process (default): a local process pool; ray: Ray "
                                                             'tasks (pip install "robotino-esmc[cluster]")')
    p.add_argument("--address", help="--backend ray: the Ray cluster to join (auto, or ray://HOST:10001); default: "
                                     "a local Ray with --jobs CPUs")
    p.add_argument("--runtime-env", metavar="JSON", help="--backend ray: a Ray runtime_env (JSON)")
    p.add_argument("--env", dest="env_id", metavar="ID",
                   help=f"the env (default {d.env_id}; RobotinoBox-v1 and -v0 give their published figures); "
                        f"another env's runs go to <out>-<ID> unless --out is given")
    p.add_argument("--out", type=Path, help=f"output folder (default {d.out}; quick {QUICK['out']})")
    p.add_argument("--quick", action="store_true", help="smoke run: 2 simulated minutes, 2 seeds (all: 18 s on a 2-core x86_64)")
    p.add_argument("--replot", action="store_true", help="redraw PNGs, summaries and claims from saved data")
    p.add_argument("--versus", nargs="+", type=Path, metavar="DIR",
                   help="other result folders (another env's, e.g. assets/data/paper-v1): their claims and this "
                        "run's side by side, a column each, in <out>/claims_versus.md")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=None, help="no progress bars")
    ns = vars(p.parse_args(argv))
    if ns["versus"] is not None:
        ns["versus"] = tuple(ns["versus"])
    chosen = ns.pop("figure")
    figs = FIGURES if "all" in chosen else tuple(chosen)
    given = {k: v for k, v in ns.items() if v is not None and k not in ("quick", "replot")}
    args = replace(d, **{**(QUICK if ns["quick"] else {}), **given}, figures=tuple(f for f in FIGURES if f in figs),
                   quick=ns["quick"], replot=ns["replot"])
    if args.env_id != d.env_id and "out" not in given:
        args = replace(args, out=Path(f"{args.out}-{args.env_id}"))
    for f in ("seeds", "jobs"):
        if getattr(args, f) < 1:
            p.error(f"--{f} must be at least 1")
    if args.first_seed < 0:
        p.error("--first-seed must be at least 0")
    _check_env_id(p, args.env_id)
    if args.backend != "ray" and (args.address or args.runtime_env):
        p.error("--address and --runtime-env are for --backend ray")
    if args.runtime_env:
        try:
            json.loads(args.runtime_env)
        except ValueError as err:
            p.error(f"--runtime-env is not JSON: {err}")
    if args.steps < 4:
        p.error("--minutes must give at least 4 epochs (2 s)")
    if not 0 <= args.fail_start_min < args.fail_end_min <= args.after_min:
        p.error("the failure window must lie inside the minutes after training")
    return args


def _check_env_id(p: argparse.ArgumentParser, env_id: str) -> None:
    """An unknown --env fails here, before any run starts (not once per run)."""
    import gymnasium as gym

    import robotino_env  # noqa: F401  registers RobotinoBox-v0 to -v4

    if env_id not in gym.registry:
        p.error(f"--env {env_id!r} is not a registered Gymnasium env (RobotinoBox: {', '.join(robotino_env.ENV_IDS)})")


def parse_weighting(argv: list[str]):
    """The command line of ``python -m benchmarks.paper weighting`` (the study of benchmarks/paper/weighting.py)."""
    from benchmarks.paper import weighting as W

    p = argparse.ArgumentParser(prog="python -m benchmarks.paper weighting", description=W.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = W.WeightingArgs()
    p.add_argument("weighting", choices=["weighting"], help="this study (python -m benchmarks.paper weighting)")
    p.add_argument("--seeds", type=int, help=f"paired seeds per cell (default {d.seeds}; quick {W.QUICK['seeds']})")
    p.add_argument("--first-seed", type=int, help="first seed (default 0)")
    p.add_argument("--minutes", type=float, help=f"simulated minutes per run (default {d.minutes:g}; quick "
                                                 f"{W.QUICK['minutes']:g})")
    every = list(dict.fromkeys([*W.FACTORS, *W.study("RobotinoBox-v2")[1]]))
    p.add_argument("--factors", nargs="+", choices=every, metavar="FACTOR",
                   help=f"the factors to vary (default all of the env's: {', '.join(W.FACTORS)}, and floor on "
                        f"RobotinoBox-v2; quick {', '.join(W.QUICK_FACTORS)}, two levels each)")
    p.add_argument("--level", type=float, help=f"collision-rate level of the time-to-level measure (default {d.level:g})")
    p.add_argument("--env", dest="env_id", metavar="ID",
                   help=f"the study's env (default {d.env_id}; published: RobotinoBox-v1's every factor, "
                        "RobotinoBox-v2's floor factor); another env's or floor's runs go to <out>-<ID>[-<floor>] "
                        "unless --out is given; --replot takes the folder's")
    p.add_argument("--surface", metavar="FLOOR", help="the floor of RobotinoBox-v2, -v3 or -v4 for every cell (gray, green, brown, "
                                                      "table; default brown)")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time, one core each (default 1)")
    p.add_argument("--backend", choices=sweep.BACKENDS, default="process", help="process (default) or ray")
    p.add_argument("--address", help="--backend ray: the Ray cluster to join")
    p.add_argument("--runtime-env", metavar="JSON", help="--backend ray: a Ray runtime_env (JSON)")
    p.add_argument("--out", type=Path, help=f"output folder (default {d.out}; quick {W.QUICK['out']})")
    p.add_argument("--quick", action="store_true", help="smoke run: 2 seeds, 1 minute, 3 cells")
    p.add_argument("--replot", action="store_true", help="table and figures again from the saved records")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=True, help="no progress bars")
    ns = vars(p.parse_args(argv))
    given = {k: (tuple(v) if isinstance(v, list) else v) for k, v in ns.items()
             if v is not None and k in ("seeds", "first_seed", "minutes", "factors", "level", "out", "env_id", "surface")}
    if "out" not in given:  # another env's or floor's study goes to a folder of its own
        env_id, surface = given.get("env_id", d.env_id), given.get("surface")
        out = W.QUICK["out"] if ns["quick"] else d.out
        if (env_id, surface) != (d.env_id, d.surface):
            out = Path(f"{out}-{env_id}" + (f"-{surface}" if surface else ""))
        given["out"] = out
    if ns["replot"]:  # the study the folder holds, where the command line does not say otherwise
        given = {**W.stored_settings(given["out"]), **given}
    quick = W.QUICK if ns["quick"] or given.get("quick") else {}
    given.pop("quick", None)
    _check_env_id(p, given.get("env_id", d.env_id))
    try:  # WeightingArgs refuses factors the env's study does not have
        args = replace(d, **{**quick, **given, "factors": given.get("factors", quick.get("factors"))}, quick=bool(quick))
    except ValueError as err:
        p.error(f"--factors: {err}")
    if args.surface is not None:
        from robotino_env.drive import V2_SURFACES

        if args.env_id not in W.floor_envs() or args.surface not in V2_SURFACES:
            p.error(f"--surface is a floor of RobotinoBox-v2, -v3 or -v4, one of {', '.join(V2_SURFACES)}; got --env {args.env_id} "
                    f"--surface {args.surface}")
    if args.first_seed < 0:
        p.error("--first-seed must be at least 0")
    if args.seeds < 2:
        p.error("--seeds must be at least 2 (the effects are paired differences over seeds)")
    if ns["jobs"] < 1:
        p.error("--jobs must be at least 1")
    if args.steps < 8:
        p.error("--minutes must give at least 8 epochs (4 s)")
    if not 0.0 <= args.level <= 1.0:
        p.error("--level is a collision rate in [0, 1]")
    if ns["backend"] != "ray" and (ns["address"] or ns["runtime_env"]):
        p.error("--address and --runtime-env are for --backend ray")
    runtime_env = None
    if ns["runtime_env"]:
        try:
            runtime_env = json.loads(ns["runtime_env"])
        except ValueError as err:
            p.error(f"--runtime-env is not JSON: {err}")
    return args, {"jobs": ns["jobs"], "progress": ns["progress"], "backend": ns["backend"], "address": ns["address"],
                  "runtime_env": runtime_env, "replot": ns["replot"]}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    import sys

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["weighting"]:  # the study has a command line of its own (it takes no figures)
        from benchmarks.paper import weighting

        args, options = parse_weighting(argv)
        return weighting.main(args, **options)
    args = parse_args(argv)
    out = Path(args.out)
    timing: dict[str, Any] = {}
    if not args.replot:
        runs = [r for f in args.figures for r in E.runs_for(f, args)]
        t0 = time.perf_counter()
        timing = execute(runs, out, args.jobs, args.progress is not False, args.backend, args.address,
                         json.loads(args.runtime_env) if args.runtime_env else None)
        timing["total_s"] = time.perf_counter() - t0
    results = {}
    for fig in args.figures:
        data = E.BUILD[fig](args)
        runs = E.runs_for(fig, args)
        runs += [r.base for r in runs if isinstance(r, FailureRun)]
        data["code"] = sweep.code_versions((load_record(r, out, any_code=True) or {}).get("code") for r in runs)
        if len(data["code"]) > 1:
            print(f"WARNING: {fig}'s runs were made by {len(data['code'])} different versions of the code (see 'code' in "
                  f"{fig}.json and runs/*.json)")
        data["config"] = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(args).items()
                          if k != "versus"}  # what to set beside it is not a setting of the figure
        data["versions"] = library_versions()
        name = E.figure_name(fig, args)
        write_json(E.figure_path(out, name, "json"), _finite(data))
        PLOT[fig](data, E.figure_path(out, name, "png"))
        print("\n".join(E.SUMMARY[fig](data)))
        results[fig] = data
    claims = write_claims(out)
    if args.versus:
        write_claims_side_by_side([*args.versus, out], out / "claims_versus.md")
    if timing:
        print(f"runs: {', '.join(f'{k} {v:.1f} s' for k, v in timing.items())}")
    print(f"wrote {', '.join(str(E.figure_path(out, E.figure_name(f, args), 'png')) for f in args.figures)}, "
          f"{out / 'claims.md'}{', ' + str(out / 'claims_versus.md') if args.versus else ''}, {out / 'runs'}/")
    return {"figures": results, "claims": claims, "timing": timing}


def _finite(x: Any) -> Any:
    """NaN and infinities become null (strict JSON)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


# ------------------------------------------------------------------------------------ claims
def _cell(e: dict[str, Any] | None, f: str = ".3f") -> str:
    if e is None or e.get("mean") is None:
        return "-"
    lo, hi = e.get("low"), e.get("high")
    ci = f" [{lo:{f}}, {hi:{f}}]" if lo is not None and hi is not None else ""
    return f"{e['mean']:{f}}{ci}"


def write_claims(out: Path) -> dict[str, Any]:
    """claims.json and claims.md from whichever figN.json exist in ``out``."""
    figs, rows, claims = claim_rows(out)
    versions = library_versions()
    n_seeds = sorted({len(f["seeds"]) for f in figs.values() if "seeds" in f})
    md = [f"# The paper's claims in {', '.join(_env_ids(figs))}", "",
          f"Values: mean over seeds [95 % Student-t interval]; {'/'.join(map(str, n_seeds))} seeds. Data: "
          "`figN.json`, `runs/`. |r|: max over tau per channel (ii), mean over tau (iv).", "",
          "| claim | quantity | value | value / check |", "|---|---|---|---|"]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    md += ["", "## Versions", ""] + [f"- {k}: {v}" for k, v in versions.items()]
    payload = {"claims": claims, "versions": versions, "figures": list(figs)}
    write_json(out / "claims.json", _finite(payload))
    write_text(out / "claims.md", "\n".join(md) + "\n")
    return payload


def _env_ids(figs: dict[str, Any]) -> list[str]:
    return sorted({f.get("config", {}).get("env_id", "RobotinoBox-v0") for f in figs.values()})


def write_claims_side_by_side(outs: Sequence[Path], path: Path) -> str:
    """One table of the claims of several result folders (each env's ``claims.md`` rows), a column per
    folder: the row's value and check in one cell, "-" where a folder lacks the row. Written to ``path``."""
    tables = []
    for out in outs:
        figs, rows, _ = claim_rows(Path(out))
        if not figs:
            raise FileNotFoundError(f"{out} holds no figN.json: run or replot the figures there first")
        tables.append((", ".join(_env_ids(figs)), {(r[0], r[1]): f"{r[2]}; {r[3]}" for r in rows}))
    keys = list(dict.fromkeys(k for _, t in tables for k in t))
    md = [f"# The paper's claims in {' and '.join(name for name, _ in tables)}", "",
          "Each cell: the value, then its check (as in each folder's `claims.md`): mean over seeds [95 % "
          "Student-t interval]. Folders: " + ", ".join(f"`{o}`" for o in outs) + ".", "",
          "| claim | quantity | " + " | ".join(name for name, _ in tables) + " |",
          "|---|---|" + "---|" * len(tables)]
    esc = lambda text: text.replace("|", "\\|")  # noqa: E731  (|r| inside a table cell)
    md += [f"| {c} | {esc(q)} | " + " | ".join(esc(t.get((c, q), "-")) for _, t in tables) + " |" for c, q in keys]
    text = "\n".join(md) + "\n"
    write_text(path, text)
    return text


def claim_rows(out: Path) -> tuple[dict[str, Any], list[list[str]], dict[str, Any]]:
    """The figures' data found in ``out``, the claims table's rows (claim, quantity, value, check) and
    the claims' numbers, from whichever figN.json exist there."""
    figs = {}
    for f in FIGURES + ("fig4_all3",):
        p = E.figure_path(out, f, "json")
        if p.exists():
            figs[f] = json.loads(p.read_text())
    rows: list[list[str]] = []
    claims: dict[str, Any] = {}
    for key, tag in (("fig4", ""), ("fig4_all3", " (all3 input)")):
        if key not in figs:
            continue
        d = figs[key]
        w = d["window"] / STEPS_PER_MIN
        claims["i" + tag.replace(" (all3 input)", "_all3")] = {"values": d["values"], "order": d["claim_i"]}
        for q in ("collision_rate", "motor_current"):
            for m, v in d["values"].items():
                rows.append([f"(i){tag}", f"{q.replace('_', ' ')}, {m}", f"first {w:g} min: {_cell(v['first'][q])}",
                             f"last {w:g} min: {_cell(v['last'][q])}"])
            c = d["claim_i"][q]
            diffs = "; ".join(f"{k}: {_cell(e)}" for k, e in c["paired_differences"].items())
            rows.append([f"(i){tag}", f"{q.replace('_', ' ')}: {c['order']} (last {w:g} min)",
                         f"means: {'holds' if c['holds_for_means'] else 'does not hold'}; "
                         f"seeds: {c['seeds_where_order_holds']}/{c['seeds']}",
                         f"paired differences {diffs}; pairs {c['pairs_seeds']}"])
        for m, v in d["values"].items():
            rows.append([f"(i){tag}", f"similar eSMCs, {m}", f"first: {_cell(v['first']['n_similar'], '.1f')}",
                         f"last: {_cell(v['last']['n_similar'], '.1f')}"])
            rows.append([f"(i){tag}", f"turning rate, {m}", f"first: {_cell(v['first']['turning_rate'])}",
                         f"last: {_cell(v['last']['turning_rate'])}"])
    if "fig5" in figs:
        d = figs["fig5"]
        claims["ii"] = d["claim_ii"]
        for label, c in d["claim_ii"].items():
            rows.append(["(ii)", f"{label}: largest max-over-tau |r|",
                         f"channels {', '.join(c['top_channels'])}; IR {', '.join(c['top_ir'])}",
                         f"per-seed top IR {', '.join(c['per_seed_top_ir'])}"])
            rows.append(["(ii)", f"{label}: front IR (1, 2, 9) vs rear IR (5, 6) vs right IR (7, 8, 9)",
                         f"front {_cell(c['front_ir'])}; rear {_cell(c['rear_ir'])}; right {_cell(c['right_ir'])}",
                         f"front - rear {_cell(c['front_minus_rear'])}; front > rear in "
                         f"{c['seeds_front_gt_rear']}/{c['seeds']} seeds"])
    if "fig6" in figs:
        d = figs["fig6"]
        w = d["window"] / STEPS_PER_MIN
        claims["iii"] = d["claim_iii"]
        for q, c in d["claim_iii"].items():
            rows.append(["(iii)", f"{q.replace('_', ' ')}, last {w:g} min: 10 vs 3 IR levels",
                         f"10: {_cell(c['levels_10'])}; 3: {_cell(c['levels_3'])}",
                         f"10 - 3: {_cell(c['difference_10_minus_3'])}; 10 <= 3 in {c['seeds_10_le_3']}/{c['seeds']} seeds"])
    if "fig7" in figs:
        d = figs["fig7"]
        claims["iv"] = d["claim_iv"]
        c = d["claim_iv"]
        ph = d["phases"]
        names = {k: f"{k} (min {v[0] / STEPS_PER_MIN:g}-{v[1] / STEPS_PER_MIN:g})" for k, v in ph.items()}
        for label, per in c["abs_r_IR1"].items():
            rows.append(["(iv)", f"|r(IR1)|, {label}",
                         "; ".join(f"{names[k]}: {_cell(per[k])}" for k in ("before", "during_settled")),
                         "; ".join(f"{names[k]}: {_cell(per[k])}" for k in ("after", "after_settled"))])
        per = c["abs_r_IR2"]["all forward"]
        rows.append(["(iv)", "|r(IR2)|, all forward (control)",
                     "; ".join(f"{names[k]}: {_cell(per[k])}" for k in ("before", "during_settled")),
                     "; ".join(f"{names[k]}: {_cell(per[k])}" for k in ("after", "after_settled"))])
        for p, per in c["behaviour"].items():
            rows.append(["(iv)", p.replace("_", " "),
                         "; ".join(f"{names[k]}: {_cell(per[k])}" for k in ("before", "during")),
                         f"{names['after']}: {_cell(per['after'])}"])
    return figs, rows, claims


def headline_table(outs: Sequence[Path]) -> str:
    """The README's claims table: per result folder (a column each, named by its env), the collision
    rate and motor current of each metric over the last 10 minutes, and the checks of claims (ii)-(iv),
    from each folder's figN.json (``claim_rows``, as its ``claims.json``); mean [95 % Student-t interval] over seeds."""
    cols = []
    for out in outs:
        figs, _, claims = claim_rows(Path(out))
        cols.append((", ".join(_env_ids(figs)), claims))
    rows: list[tuple[str, list[str]]] = []
    for q, unit in (("collision_rate", ""), ("motor_current", " (A)")):
        for m in ("correlation", "euclidean", "exact"):
            rows.append((f"(i) {q.replace('_', ' ')}{unit}, {m}, last 10 min",
                         [_cell(c["i"]["values"][m]["last"][q]) for _, c in cols]))
        rows.append((f"(i) {q.replace('_', ' ')}: euclidean - correlation (seeds with correlation lower)",
                     [f"{_cell(c['i']['order'][q]['paired_differences']['euclidean - correlation'])} "
                      f"({c['i']['order'][q]['pairs_seeds']['correlation < euclidean']}/{c['i']['order'][q]['seeds']})"
                      for _, c in cols]))
    for label in ("forward x3", "backward x3"):
        rows.append((f"(ii) {label}: front - rear IR abs r (seeds front > rear)",
                     [f"{_cell(c['ii'][label]['front_minus_rear'])} ({c['ii'][label]['seeds_front_gt_rear']}/"
                      f"{c['ii'][label]['seeds']})" for _, c in cols]))
    rows.append(("(iii) collision rate, 10 - 3 IR levels (seeds 10 <= 3)",
                 [f"{_cell(c['iii']['collision_rate']['difference_10_minus_3'])} "
                  f"({c['iii']['collision_rate']['seeds_10_le_3']}/{c['iii']['collision_rate']['seeds']})"
                  for _, c in cols]))
    rows.append(("(iv) abs r(IR1), all forward: before / during / after the failure",
                 [" / ".join(_cell(c["iv"]["abs_r_IR1"]["all forward"][k]) for k in ("before", "during_settled", "after_settled"))
                  for _, c in cols]))
    md = ["| quantity | " + " | ".join(name for name, _ in cols) + " |", "|---|" + "---|" * len(cols)]
    md += [f"| {q} | " + " | ".join(v) + " |" for q, v in rows]
    return "\n".join(md) + "\n"
