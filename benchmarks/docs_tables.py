"""The docs' results and performance pages, written from the committed records in ``assets/data/``.

    python -m benchmarks.docs_tables            # write docs/results.md and docs/performance.md
    python -m benchmarks.docs_tables --check    # write nothing; exit 1 naming the pages that differ

``docs/results.md``: per ``compare-*/summary.json`` the comparison's headline table
(:func:`benchmarks.compare.report.short_table`); per ``paper-*/claims.json`` the paper's claims (the
rows of ``claims.md``, :func:`benchmarks.paper.cli.claim_rows`, from the folder's ``figN.json``); the
weighting study's default cell and its table of factor effects (``weighting/weighting.json``,
:func:`benchmarks.paper.weighting.report`); the drive identification's per-floor tables
(``identify/floors.md``) and its convergence checks (``identify/v2_checks.json``). Every such folder
found is shown, sorted by name, so a newly committed record gets its own section.

Only the records git tracks are read (:class:`Records`): a run in progress that writes into
``assets/data/`` changes no page until its files are added. Outside a git work tree every file counts.

``docs/performance.md``: one table per speed record (``speed/``, ``identify/``, ``vector/``,
``agent-memory/``, ``real/``), with the columns figure | value | machine | date | commit | command.
Machine, date, commit and command are read from the record's own fields (:func:`provenance`); where
a record has no such field the cell is "-". The library versions of every record close the page.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
#: where the records are read from (tests point it at a copy)
RECORDS = ROOT / "assets" / "data"
DOCS = ROOT / "docs"
PAGES = ("results.md", "performance.md")
HEADER = ("% Written by `python -m benchmarks.docs_tables` from the records in assets/data/: edit the generator "
          "(benchmarks/docs_tables.py), not this page.")
VERSION_KEYS = ("python", "numpy", "mujoco", "gymnasium", "stable-baselines3", "torch", "robotino-esmc")
COLUMNS = ("figure", "value", "machine", "date", "commit", "command")


# ------------------------------------------------------------------------------------------- helpers
def _load(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())


def _tracked(root: Path) -> set[Path] | None:
    """The files under ``root`` that git tracks, or None where ``root`` lies in no git work tree."""
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return {root / name for name in out.decode().split("\0") if name}


class Records:
    """The records under a folder: in a git work tree the files git tracks there (a record shows on the
    pages once it is added), elsewhere every file."""

    def __init__(self, root: Path):
        self.root = root
        self.tracked = _tracked(root)

    def glob(self, pattern: str) -> list[Path]:
        return sorted(p for p in self.root.glob(pattern) if self.tracked is None or p in self.tracked)

    def has(self, path: Path) -> bool:
        return path.is_file() and (self.tracked is None or path in self.tracked)

    def shown(self, path: Path) -> str:
        """A record's path as the page names it: under ``assets/data/``, wherever the folder lies."""
        return "/".join(["assets/data", *path.relative_to(self.root).parts])


def cell(text: Any) -> str:
    """A table cell: pipes escaped, line breaks joined."""
    return str(text).replace("|", r"\|").replace("\n", " ")


def table(head: list[str] | tuple[str, ...], rows: list[list[Any]]) -> list[str]:
    return (["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows])


def versions_line(versions: dict[str, Any] | None) -> str:
    if not versions:
        return "Library versions: not recorded."
    return "Library versions: " + ", ".join(f"{k} {versions[k]}" for k in VERSION_KEYS if k in versions) + "."


# ------------------------------------------------------------------------------------------- results
def compare_section(path: Path, records: Records) -> list[str]:
    """One ``compare-*`` folder: the short table of its summary."""
    from benchmarks.compare.report import short_table

    s = _load(path)
    folder = path.parent
    env = s["env_id"] + (f" with {s['env_kwargs']}" if s["env_kwargs"] else "")
    seeds = "/".join(str(n) for n in sorted({len(g["seeds"]) for g in s["groups"]}))
    return [f"### `{folder.name}`: {env}", "",
            f"From `{records.shown(path)}`: {env}, {s['runs']} runs, {seeds} seeds per row, a budget of "
            f"{s['budget']:,} env steps per run (0.5 simulated seconds a step). Values: interquartile mean over "
            f"seeds [{s['confidence'] * 100:g} % stratified-bootstrap interval]. Window: the mean of the last "
            f"{s['window']:,} steps before the checkpoint; AUC: the mean of the whole curve up to it; "
            f"\"first\" and \"sustained\": the runs whose trailing collision rate reached {s['threshold']:g} "
            f"(sustained: and stayed there) within the horizon, and their median step; source: whose curves "
            f"(fitted: PPO's and DQN's runs of that budget, with their updates); frozen: the saved model "
            f"evaluated deterministically on {s['eval_episodes']} held-out episodes of {s['eval_steps']} steps. "
            f"Every checkpoint and pairwise comparison: `{records.shown(folder / 'results.md')}`. The runs were "
            f"made by {len(s['code'])} version(s) of the code.", "",
            short_table(s).rstrip("\n"), "",
            versions_line(s.get("versions")), "",
            "Redraw `results.md`, `summary.json` and the figures from the folder's runs:", "",
            "```bash", f"python -m benchmarks.compare --replot --out {records.shown(folder)}", "```", ""]


def _claims_md_rows(folder: Path) -> list[list[str]]:
    """The rows of a folder's ``claims.md`` table (claim, quantity, value, check), where no figN.json is."""
    text = (folder / "claims.md").read_text() if (folder / "claims.md").exists() else ""
    return [[c.strip() for c in line.strip().strip("|").split(" | ")] for line in text.splitlines()
            if line.startswith("| (")]


def paper_section(path: Path, records: Records) -> list[str]:
    """One ``paper-*`` folder: the rows of its claims table, the command that made its runs."""
    from benchmarks.paper.cli import _env_ids, claim_rows

    folder = path.parent
    figs, rows, _ = claim_rows(folder)
    if not figs:
        rows = _claims_md_rows(folder)
    claims = _load(path)
    env = ", ".join(_env_ids(figs)) if figs else "-"
    config = next((f["config"] for f in figs.values() if "config" in f), {})
    seeds = "/".join(str(n) for n in sorted({len(f["seeds"]) for f in figs.values() if "seeds" in f})) or "-"
    data = ", ".join(f"`{k}.json`" for k in claims.get("figures", figs))
    lines = [f"### `{folder.name}`: {env}", "",
             f"From `{records.shown(folder)}/` ({data}; `claims.json`, `claims.md`): {env}, {seeds} seeds, "
             f"{_minutes(config)} simulated minutes of learning per run. Values: mean over seeds [95 % "
             "Student-t interval]; \\|r\\|: the largest over the lags per channel in (ii), the mean over the lags "
             "in (iv).", "",
             *table(["claim", "quantity", "value", "value / check"], rows), "",
             versions_line(claims.get("versions")), ""]
    if config:
        cmd = f"python -m benchmarks.paper all --seeds {config['seeds']} --minutes {config['minutes']:g} --env {env}"
        lines += ["The runs, figures and claims again (into `results/`):", "", "```bash", cmd]
        if "fig4_all3" in figs:
            lines.append(f"python -m benchmarks.paper fig4 --fig4-input all3 --seeds {config['seeds']} "
                         f"--minutes {config['minutes']:g} --env {env}")
        lines += ["```", ""]
    return lines


def _minutes(config: dict[str, Any]) -> str:
    return "-" if config.get("minutes") is None else f"{config['minutes']:g}"


def _default_cell(result: dict[str, Any]) -> dict[str, Any]:
    return next(v for levels in result["factors"].values() for v in levels.values() if v["default"])


def _effect(e: dict[str, Any], f: str = ".4f") -> str:
    return f"{e['difference']:+{f}} [{e['low']:+{f}}, {e['high']:+{f}}]"


def weighting_section(path: Path, records: Records) -> list[str]:
    """One weighting study (a ``weighting*`` folder): its default cell, then the effects of every factor level."""
    import numpy as np

    from benchmarks.paper.weighting import record_cell, report

    r = _load(path)
    name = path.parent.name
    runs = records.glob(f"{name}/runs/weighting__default__*.json")
    env = "-"
    if runs:  # the cell's env, from a run record of the default cell (an older weighting.json does not hold it)
        cell = record_cell(_load(runs[0]))
        env = cell["env_id"] + (f" on {cell['env_kwargs']['surface']}" if cell["env_kwargs"].get("surface") else "")
    d = _default_cell(r)
    m, e = d["metrics"], d["effects"]
    rows = []
    for q, unit in (("collision", ""), ("motor_current", " (A)")):
        for h in r["horizons_min"]:
            key = f"{h:g}"
            x = e[f"{q}_auc{key}"]
            rows.append([f"{q.replace('_', ' ')}{unit}, first {key} min",
                         f"{np.mean(m['correlation']['areas'][q][key]):.4f}",
                         f"{np.mean(m['euclidean']['areas'][q][key]):.4f}", _effect(x),
                         f"{x['p_improvement']:.2f} [{x['p_low']:.2f}, {x['p_high']:.2f}]",
                         f"{x['seeds_correlation_lower']}/{x['seeds']}"])
    t = e["time_to_level"]
    reach = {k: f"{sum(m[k]['reached_level'])}/{len(m[k]['reached_level'])}: "
                f"{np.mean(m[k]['time_to_level_epochs']):.0f}" for k in ("correlation", "euclidean")}
    rows.append([f"epochs to a sustained collision rate of {r['level']:g}", reach["correlation"], reach["euclidean"],
                 _effect(t, ".0f"), f"{t['p_improvement']:.2f} [{t['p_low']:.2f}, {t['p_high']:.2f}]",
                 f"{t['seeds_correlation_lower']}/{t['seeds']}"])
    factors = [line for line in report(r).splitlines() if line.startswith("|")]
    n = len(r["seeds"])
    return [f"From `{records.shown(path)}`: {env}, {n} paired seeds per cell, {r['minutes']:g} simulated "
            f"minutes per run. Each cell runs the correlation and the Euclidean controller on the same seeds (same "
            f"start pose, same env noise); the default cell is {env} with the agent's defaults. Areas: the mean "
            f"collision rate (or motor current) per epoch over the first N minutes. Effect: correlation minus "
            f"Euclidean, paired by seed, mean [95 % bootstrap interval over the {n} pairs]; negative: correlation "
            f"better. Paired win rate: the share of seeds on which correlation has the lower area (ties count half) "
            f"[95 % interval]. Time to level: the first epoch from which the trailing "
            f"{r['level_window_min']:g}-minute collision rate stays at or below {r['level']:g}; a run that never "
            f"gets there counts as its length (a mean marked + is then a lower bound).", "",
            f"#### The default cell of `{name}`", "",
            *table(["measure", "correlation", "Euclidean", "effect (correlation - Euclidean)",
                    "paired win rate (correlation lower)", "seeds with correlation lower"], rows), "",
            f"#### Every factor level of `{name}`", "",
            "One factor changed at a time; the default level's row repeats the default cell.", "",
            *factors, "",
            versions_line(r.get("versions")) + f" The runs were made by {len(r['codes'])} version(s) of the code.", "",
            f"The table and figures again from the folder's {len(records.glob(f'{name}/runs/*.json'))} run records:", "",
            "```bash", f"python -m benchmarks.paper weighting --replot --out {records.shown(path.parent)}", "```", ""]


def record_drive(rec: dict[str, Any]) -> str:
    """The drive a v2_checks or v2_soak record ran (its ``config["drive"]``; v2's records predate the option)."""
    return (rec.get("config") or {}).get("drive", "v2")


def identify_section(folder: Path, records: Records) -> list[str]:
    """The drive identification: floors.md's tables, then the convergence of each floor's preset."""
    lines: list[str] = []
    floors = folder / "floors.md"
    if records.has(floors):
        head, *rest = floors.read_text().rstrip("\n").splitlines()
        lines += ["### The held-out runs per floor", "",
                  f"From `{records.shown(floors)}`: RobotinoBox's drive versions (v4 / v3 / v2 / v1 / v0 in the headers: "
                  "the simulation with that drive; rec: the recording) replayed with the set-points and timing of "
                  "a real Robotino's recorded runs (`assets/data/wheel-slippage/`), on the runs held out of the "
                  f"fit: {head.lstrip('# ').split('(', 1)[-1].rstrip(')')}.",
                  *rest, "",
                  "Again (into `results/identify/`, with `table.md`, `errors.md` and plots):", "",
                  "```bash", "python -m benchmarks.identify", "```", ""]
    for checks in records.glob(f"{folder.name}/v*_checks*.json"):
        c = _load(checks)
        drive, tol = record_drive(c), c["tolerance_percent"]
        # a merged record (v2_checks --merge) keeps each part's config: each part is shown with its own, a floor
        # with the last part that ran it (the merge keeps that part's figures)
        configs = c.get("configs") or [c["config"]]
        owner = {s: i for i, cfg in enumerate(configs) for s in cfg["surfaces"]}
        parts = [(cfg, [s for s in c["floors"] if owner.get(s) == i]) for i, cfg in enumerate(configs)]
        parts = [(cfg, surfaces) for cfg, surfaces in parts if surfaces]
        lines += [f"### Convergence of each floor's preset, RobotinoBox-{drive} (`{checks.name}`)", "",
                  f"From `{records.shown(checks)}`: RobotinoBox-{drive}, each floor's preset at its own timestep "
                  f"(or those named) against a reference of {c['config']['reference'] * 1000:g} ms. Worst: the "
                  "largest difference to the reference, in %.", ""]
        for cfg, surfaces in parts:
            box_epochs = cfg["box_epochs"]
            rows = [[s, f"{float(ts) * 1000:g} ms", f"{row['worst_free']:.2f}",
                     f"{row['worst_box']:.2f}" if box_epochs else "-",
                     "yes" if row["worst_free"] <= tol["free"] and row["worst_box"] <= tol["box"] else "no"]
                    for s in surfaces for ts, row in c["floors"][s]["timesteps"].items()]
            box = f" and in the default box ({box_epochs} random actions per seed)" if box_epochs else " (no box runs)"
            command = ("python -m benchmarks.identify.v2_checks" + (f" --drive {drive}" if drive != "v2" else "")
                       + (f" --surfaces {' '.join(surfaces)}" if len(surfaces) < 4 else "")
                       + (f" --timesteps {' '.join(f'{t:g}' for t in cfg['timesteps'])}" if cfg.get("timesteps") else "")
                       + (f" --seeds {' '.join(map(str, cfg['seeds']))}" if cfg["seeds"] != [0, 1, 2] else "")
                       + (f" --epochs {cfg['epochs']}" if cfg["epochs"] != 400 else "")
                       + (f" --box-epochs {box_epochs}" if box_epochs != 200 else "")
                       + (" --speed-timesteps" if cfg.get("speed_timesteps") == [] else "")
                       + (f" --out {cfg['out']}" if c.get("configs") and cfg.get("out") else ""))
            lines += [f"{', '.join(surfaces)}: on a free floor (switch peaks, forward and stall currents, per seed the "
                      f"mean utility and its terms over {cfg['epochs']} random actions; seeds "
                      f"{', '.join(map(str, cfg['seeds']))}){box}.", "",
                      *table(["floor", "timestep", "worst difference, free floor (%)", "worst difference, box (%)",
                              f"within {tol['free']:g} % (free) and {tol['box']:g} % (box)"], rows), "",
                      "```bash", command, "```", ""]
        if c.get("configs"):
            merged = " ".join(cfg["out"] for cfg in configs if cfg.get("out"))
            lines += ["Joined into one record:", "", "```bash",
                      f"python -m benchmarks.identify.v2_checks --drive {drive} --merge {merged} --out {records.shown(checks)}",
                      "```", ""]
        lines += [versions_line(c.get("versions")), ""]
    return lines


def results_page(records: Records) -> str:
    compare = records.glob("compare-*/summary.json")
    paper = records.glob("paper-*/claims.json")
    lines = [HEADER, "", "# Results", "",
             "The tables of the experiments, as their committed records in `assets/data/` give them. Each "
             "section names its record and its env version and ends with the command that makes it again. "
             "The page itself is written from the records:", "",
             "```bash", "python -m benchmarks.docs_tables          # this page and the performance page",
             "python -m benchmarks.docs_tables --check  # do they match the records?", "```", "",
             "## eSMC against deep RL", "",
             "The eSMC controller (correlation, Euclidean and exact matching) against MFEC, PPO and DQN (two "
             "hyperparameter sets each, on the plain observation and on a stack of the last observations) and "
             "a random policy. One section per committed comparison.", ""]
    for p in compare:
        lines += compare_section(p, records)
    lines += ["## The paper's claims", "",
              "The quantities behind each claim of Maye & Engel's paper, from the runs of its Figs. 3-7. One "
              "section per committed run.", ""]
    for p in paper:
        lines += paper_section(p, records)
    weighting = records.glob("weighting/weighting.json") + records.glob("weighting-*/weighting.json")
    if weighting:
        lines += ["## When does the weighting help?", "",
                  "Correlation-weighted against Euclidean matching, one factor at a time around a default cell. "
                  "One section per committed study.", ""]
    for p in weighting:
        lines += [f"### `{p.parent.name}`", ""] + weighting_section(p, records)
    identify = identify_section(records.root / "identify", records)
    if identify:
        lines += ["## The drive against a real Robotino", ""] + identify
    return "\n".join(lines).rstrip("\n") + "\n"


# --------------------------------------------------------------------------------------- performance
def _load_text(load: Any) -> str | None:
    if not load:
        return None
    return "load average " + " / ".join(f"{x:.1f}" for x in load)


def provenance(rec: dict[str, Any]) -> dict[str, str]:
    """machine, date, commit and command of a record, each from the record's own fields, "-" where it has none.

    machine: ``machine`` (cpu, cores, load average) or ``measured.machine``, else the architecture of
    ``versions.machine`` with ``cores_allowed`` / ``cpus`` and ``load_average`` / ``loadavg``; date:
    ``date``, ``machine.date`` or ``measured.date``; commit: ``commit``, ``machine.commit``,
    ``commits.this`` or ``measured.code``; command: ``command`` or ``measured.command``."""
    m = rec.get("machine") if isinstance(rec.get("machine"), dict) else {}
    measured = rec.get("measured") or {}
    if m:
        parts = [m.get("cpu"), f"{m['cores']} cores" if m.get("cores") else None,
                 _load_text(m.get("load_average") or m.get("load_average_before"))]
    elif measured.get("machine"):
        parts = [measured["machine"]]
    else:
        cores = rec.get("cores_allowed") or rec.get("cpus")
        parts = [(rec.get("versions") or {}).get("machine"), f"{cores} cores" if cores else None,
                 _load_text(rec.get("load_average") or rec.get("loadavg"))]
    machine = ", ".join(p for p in parts if p) or "-"
    date = rec.get("date") or m.get("date") or measured.get("date") or "-"
    commit = rec.get("commit") or m.get("commit") or (rec.get("commits") or {}).get("this") or measured.get("code") or "-"
    command = rec.get("command") or measured.get("command") or "-"
    return {"machine": machine, "date": date, "commit": commit, "command": f"`{command}`" if command != "-" else "-"}


def env_speed_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    out = []
    for r in rec["results"]:
        at = f"{r['env']}, timestep {r['timestep'] * 1000:g} ms"
        out += [(f"{at}: epochs/s (real-time factor)", f"{r['env_epochs_per_s']:,.1f} ({r['real_time_factor']:,.0f}x)"),
                (f"{at}: env over bare `mj_step` / over bare `mujoco.rollout`",
                 f"{r['ratio_to_mj_step']:.2f} / {r['ratio_to_rollout']:.2f}")]
    return out


def ab_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    against = rec["commits"]["against"]
    return [(f"{r['figure']}: epochs/s, this commit / {against}",
             f"{r['this_epochs_per_s']:,.1f} / {r['against_epochs_per_s']:,.1f} (x{r['ratio']:.3f})")
            for r in rec["results"]]


def vector_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    threads = rec["config"]["threads"]
    out = []
    for r in rec["results"]:
        vec = " / ".join(f"{r[f'vector_{t}_epochs_per_s']:,.1f} (x{r[f'vector_{t}_over_singles']:.2f})" for t in threads)
        out.append((f"N = {r['robots']}: robot-epochs/s, singles / sync / vector on "
                    f"{' / '.join(map(str, threads))} thread(s) (x singles)",
                    f"{r['singles_epochs_per_s']:,.1f} / {r['sync_epochs_per_s']:,.1f} / {vec}"))
    p = rec.get("ppo")
    if p:
        out.append((f"PPO-zoo, {p['n_envs']} envs: learning steps/s, `SB3VecEnv` on 2 threads / `DummyVecEnv`",
                    f"{p['bridge_2_threads_steps_per_s']:,.1f} / {p['dummy_steps_per_s']:,.1f} "
                    f"(x{p['bridge_over_dummy']:.2f})"))
    c = rec.get("ceiling")
    if c:
        out.append((f"{c['robots']} single envs: robot-epochs/s, one process / two processes at once",
                    f"{c['one_process_epochs_per_s']:,.1f} / {c['two_processes_epochs_per_s']:,.1f} "
                    f"(x{c['two_over_one']:.2f})"))
    a = rec.get("single_ab")
    if a:
        out.append(("a single env, `single_ab`: epochs/s, now / before",
                    f"{a['now_epochs_per_s']:,.1f} / {a['before_epochs_per_s']:,.1f} (x{a['now_over_before']:.3f})"))
    return out


def memory_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    mib = 2.0**20
    out = [("start: RSS after the imports / with the env / after 200 agent steps",
            f"{rec['rss_imports'] / mib:.0f} / {rec['rss_env'] / mib:.0f} / {rec['rss_warm'] / mib:.0f} MiB")]
    for r in rec["rows"]:
        a = r["arrays"]["total"]
        trimmed = "-" if r.get("rss_trimmed") is None else f"{r['rss_trimmed'] / mib:.0f} MiB"
        out += [(f"{r['steps']:,} steps: stored eSMCs; RSS (after `malloc_trim`); the agent's arrays, allocated (used)",
                 f"{r['stored_esmcs']:,}; {r['rss'] / mib:.0f} MiB ({trimmed}); "
                 f"{a['capacity'] / mib:.1f} MiB ({a['used'] / mib:.1f})"),
                (f"{r['steps']:,} steps: median agent step / env step",
                 f"{r['agent_median_ms']:.2f} / {r['env_median_ms']:.2f} ms")]
    return out


def soak_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    return [(f"RobotinoBox-{record_drive(rec)}, {s}: {f['epochs']:,} random epochs", f"{f['refusals']} refusals, {f['non_finite']} non-finite, "
             f"{f['episodes']} episodes; {f['seconds']:,.0f} s ({f['epochs'] / f['seconds']:,.0f} epochs/s)")
            for s, f in rec["floors"].items()]


def twin_rows(rec: dict[str, Any]) -> list[tuple[str, str]]:
    out = [("twin, client in the same process: GETs/s on one connection", f"{rec['twin_get_per_s_one_connection']:,.0f}")]
    reads = rec.get("lockstep_epochs_per_s_data_reads")
    out.append(("`RobotinoReal-v1`, lockstep twin in the same process: epochs/s" + (" (readings through `GET /data/`)"
                                                                                    if reads else ""),
                f"{rec['lockstep_epochs_per_s']:,.1f}" + (f" ({reads:,.1f})" if reads else "")))
    p = rec.get("twin_process")
    if p:
        out += [("twin as its own process: GETs/s on one connection; GETs per second of its CPU",
                 f"{p['twin_get_per_s_one_connection']:,.0f}; {p['twin_get_per_cpu_s']:,.0f}"),
                ("twin as its own process: lockstep epochs/s (readings through `GET /data/`)",
                 f"{p['lockstep_epochs_per_s']:,.1f} ({p['lockstep_epochs_per_s_data_reads']:,.1f})")]
    for key, scale in (("wall_x10", 10), ("wall_x1", 1)):
        w = rec.get(key)
        if w:
            late = " / ".join(f"{x * 1000:.1f}" for x in w["sample_lateness_wall_s_p50_p99_max"])
            out.append((f"time scale {scale}, {w['epochs']:,} epochs: wall s; median epoch s (target); watchdog stops; "
                        "sample lateness p50 / p99 / max",
                        f"{w['wall_s']:.1f}; {w['epoch_s_median']:.3f} ({w['target_epoch_s']:g}); {w['watchdog_stops']}; "
                        f"{late} ms"))
    return out


#: kind of record -> (section title, what it measures, the command that makes such a record, its rows)
KINDS: dict[str, tuple[str, str, str, Any]] = {
    "env_speed": ("The env step", "RobotinoBox's epochs per second on one core, against the bare physics of its "
                  "own model in the same run (medians of interleaved rounds).",
                  "python -m benchmarks.speed env", env_speed_rows),
    "ab_speed": ("This code against another commit", "The same figures timed on this tree and on another commit, "
                 "in interleaved rounds (medians; ratio: this over the other).",
                 "python -m benchmarks.speed ab --against REV", ab_rows),
    "vector_speed": ("The vector env", "RobotinoBox-v1's vector env with N robots against N single envs stepped "
                     "one after the other (singles) and against `SyncVectorEnv` (sync), in robot-epochs per wall "
                     "second (medians of interleaved rounds); PPO's learning speed on the vector env; the machine's "
                     "own two-process ceiling.", "python -m benchmarks.speed vector", vector_rows),
    "agent_memory": ("Memory of a learning agent", "One fresh process learning online on RobotinoBox-v1 (correlation "
                     "metric, one thread, seed 0): its resident memory, the agent's own arrays and the step times "
                     "at each checkpoint.", "python -m benchmarks.speed agent", memory_rows),
    "soak": ("An identified drive soaked", "RobotinoBox-v2 (or the record's drive, v3 or v4) on each floor's preset, "
             "uniformly random actions, episodes of 9,600 epochs: refused states and non-finite values counted, and "
             "the time it took.",
             "python -m benchmarks.identify.v2_soak", soak_rows),
    "twin": ("The twin over HTTP", "`RobotinoReal-v1` against the twin that serves the Robotino's REST API: request "
             "rates, lockstep epochs per second, and wall-clock runs at time scales 10 and 1.",
             "python -m benchmarks.real speed", twin_rows),
}
PERFORMANCE_FOLDERS = ("speed", "identify", "vector", "agent-memory", "real")


def kind_of(rec: Any) -> str | None:
    """Which of :data:`KINDS` a record is, or None (no table reads it)."""
    if not isinstance(rec, dict):
        return None
    if rec.get("benchmark") in KINDS:
        return rec["benchmark"]
    if isinstance(rec.get("floors"), dict) and all("refusals" in f for f in rec["floors"].values()):
        return "soak"
    if "lockstep_epochs_per_s" in rec:
        return "twin"
    return None


def performance_records(records: Records) -> tuple[dict[str, list[tuple[Path, dict]]], list[Path]]:
    """The speed records by kind, and the JSON files of those folders that no table reads."""
    found: dict[str, list[tuple[Path, dict]]] = {k: [] for k in KINDS}
    other = []
    for folder in PERFORMANCE_FOLDERS:
        for path in records.glob(f"{folder}/*.json"):
            rec = _load(path)
            kind = kind_of(rec)
            if kind is None:
                other.append(path)
            else:
                found[kind].append((path, rec))
    return found, other


def performance_page(records: Records) -> str:
    found, _ = performance_records(records)
    lines = [HEADER, "", "# Performance", "",
             "Speed and memory, as the committed records in `assets/data/` give them: one table per record, "
             "each row one figure. Machine, date, commit and command are the record's own; \"-\" where the "
             "record does not hold one. Rates depend on the machine and on what else ran on it (the load "
             "average), so compare rows of one record, or of records from the same machine and date. The "
             "command under each section's title makes a new record of that kind; its `--help` gives the "
             "options and where it writes. This page is written by `python -m benchmarks.docs_tables`.", ""]
    for kind, recs in found.items():
        if not recs:
            continue
        title, what, command, rows_of = KINDS[kind]
        lines += [f"## {title}", "", what, "", "```bash", command, "```", ""]
        for path, rec in recs:
            p = provenance(rec)
            lines += [f"### `{records.shown(path)}`", ""]
            env = rec.get("environment")
            if env:
                lines += ["Run with " + ", ".join(f"`{k}={v}`" for k, v in env.items()) + " in the environment.", ""]
            lines += table(COLUMNS, [[f, v, p["machine"], p["date"], p["commit"], p["command"]] for f, v in rows_of(rec)])
            lines.append("")
    rows = [[f"`{records.shown(path)}`"] + [(rec.get("versions") or {}).get(k, "-") for k in VERSION_KEYS]
            for recs in found.values() for path, rec in recs]
    lines += ["## Library versions", "", "As each record holds them.", "", *table(["record", *VERSION_KEYS], rows), ""]
    return "\n".join(lines).rstrip("\n") + "\n"


# --------------------------------------------------------------------------------------- command line
def pages(root: Path | None = None) -> dict[str, str]:
    """Each page's name (under docs/) and the text the records under ``root`` (default :data:`RECORDS`) give it."""
    records = Records(RECORDS if root is None else root)
    return {"results.md": results_page(records), "performance.md": performance_page(records)}


def differing(written: dict[str, str], docs: Path) -> list[Path]:
    """The pages whose file in ``docs`` is missing or differs from ``written``."""
    return [docs / name for name, text in written.items()
            if not (docs / name).exists() or (docs / name).read_text(encoding="utf-8") != text]


def _name(path: Path) -> str:
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.docs_tables",
                                     description="Write docs/results.md and docs/performance.md from the records "
                                                 "in assets/data/ that git tracks.")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1, naming them, if the pages differ from what the records give")
    parser.add_argument("--records", type=Path, default=None, metavar="DIR",
                        help="the folder of the records (default assets/data); the pages name them under assets/data/")
    parser.add_argument("--docs", type=Path, default=None, metavar="DIR", help="the folder of the pages (default docs)")
    args = parser.parse_args(argv)
    root = RECORDS if args.records is None else args.records
    docs = DOCS if args.docs is None else args.docs
    written = pages(root)
    stale = differing(written, docs)
    if args.check:
        if stale:
            print("differ from the records (python -m benchmarks.docs_tables writes them): "
                  + ", ".join(_name(p) for p in stale))
            return 1
        print("the pages match the records: " + ", ".join(_name(docs / n) for n in written))
        return 0
    for path in stale:
        path.write_text(written[path.name], encoding="utf-8")
    print(("wrote " + ", ".join(_name(p) for p in stale)) if stale else "the pages were up to date")
    records = Records(root)
    _, other = performance_records(records)
    if other:
        print("JSON records of " + ", ".join(f"{f}/" for f in PERFORMANCE_FOLDERS) + " that the performance page "
              "does not show: " + ", ".join(records.shown(p) for p in other))
    return 0


if __name__ == "__main__":
    sys.exit(main())
