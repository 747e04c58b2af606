"""Replay the real Robotino's recordings in the simulation and compare, drive by drive.

    python -m benchmarks.identify                         # v4, v3, v2, v1 and v0 against every committed recording
    python -m benchmarks.identify --drive v1 --quick      # the forward runs only (seconds)

For each drive it replays every run of ``assets/data/wheel-slippage/`` (4 surfaces, 24 directions,
0.1-0.3 m/s) and the two spin files with the recorded set-points and timing (``replay``), and
writes to ``results/identify/``: ``runs_<drive>.csv`` (per run and motor: steady current and
velocity, recorded and simulated), ``table.md`` (the steady-state table the identification is
measured by, recorded against each drive), ``errors.md`` (RMS errors per surface and split, step
response, spin transients) and plots ``<drive>_forward.png`` and ``<drive>_directions.png`` (sim over
recorded).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from benchmarks.common import library_versions
from benchmarks.identify import compare, data, replay
from robotino_env.drive import get_drive

OUT = Path("results/identify")


def split_of(rec: data.Recording) -> str:
    """The fit's split: 'train', 'heldout-direction', 'heldout-speed' or 'heldout-surface'."""
    return data.split_of(rec)


def run_metrics(rec: data.Recording, tr: replay.SimTrace) -> dict:
    sp = rec.setpoint[0]
    out = {
        "name": rec.name, "surface": rec.surface, "speed": rec.speed, "direction": rec.direction_deg,
        "split": data.split_of(rec),
        "rec_current": compare.steady(rec.t, rec.current), "sim_current": compare.steady(tr.t, tr.current),
        "rec_velocity": compare.steady(rec.t, rec.velocity), "sim_velocity": compare.steady(tr.t, tr.velocity),
        "setpoint": sp, "driven": compare.driven(sp),
        "rec_tracking": compare.tracking(rec.t, rec.velocity, rec.setpoint),
        "sim_tracking": compare.tracking(tr.t, tr.velocity, rec.setpoint),
        "velocity_rms": compare.velocity_rms(rec.velocity, tr.velocity),
        "rec_t50": compare.response_time(rec.t, rec.velocity, rec.setpoint, 0.5),
        "sim_t50": compare.response_time(tr.t, tr.velocity, rec.setpoint, 0.5),
        "rec_body_speed": compare.body_speed(rec.t, rec.pose),
        "sim_body_speed": compare.body_speed(tr.t, tr.pose),
        "rec_first_current": compare.first_epoch_current(rec.t, rec.current, rec.setpoint),
        "sim_first_current": compare.first_epoch_current(tr.t, tr.current, rec.setpoint),
    }
    return out


def drive_for(spec: str, fit_path: Path):
    """A function surface -> Drive: a preset's name ("v0", "v1") for every surface, "v2", "v3" or "v4" with
    each surface's preset (``surface=``), or "fit", the
    fitted constants of ``fit_path`` with each surface's friction (the spins' unknown floor: table's)."""
    from robotino_env.drive import SURFACE_DRIVES, V2_SURFACES

    if spec in SURFACE_DRIVES:  # the preset of each recorded floor
        return lambda surface: get_drive(spec, surface if surface in V2_SURFACES else SPIN_SURFACE)
    if spec != "fit":
        drive = get_drive(spec)
        return lambda surface: drive
    from benchmarks.identify import fit

    params = fit.params_from_json(json.loads(fit_path.read_text())["params"])
    return lambda surface: params.drive(surface if surface in params.friction else SPIN_SURFACE)


#: The spins' floor is not named in the dataset; the fitted drive replays them with this surface's friction.
SPIN_SURFACE = "table"


def replay_all(drive_of, recordings) -> tuple[list[dict], dict]:
    rows, traces, envs = [], {}, {}
    for rec in recordings:
        if rec.surface not in envs:
            envs[rec.surface] = replay.make_env(drive_of(rec.surface))
        tr = replay.replay(rec, env=envs[rec.surface])
        rows.append(run_metrics(rec, tr))
        traces[rec.name] = tr
    return rows, traces


def surface_errors(rows: list[dict]) -> dict:
    """RMS over runs and motors of the steady current (A) and steady velocity (rad/s) errors, the
    mean velocity RMS over the whole run, the mean steady tracking of driven motors (recorded, sim)."""
    cur = np.concatenate([r["sim_current"] - r["rec_current"] for r in rows])
    vel = np.concatenate([r["sim_velocity"] - r["rec_velocity"] for r in rows])
    rt = np.concatenate([r["rec_tracking"][r["driven"]] for r in rows])
    st = np.concatenate([r["sim_tracking"][r["driven"]] for r in rows])
    return {
        "n": len(rows),
        "current_rms": float(np.sqrt(np.mean(cur ** 2))),
        "velocity_rms": float(np.sqrt(np.mean(vel ** 2))),
        "series_velocity_rms": float(np.mean([r["velocity_rms"] for r in rows])),
        "rec_tracking": float(np.mean(rt)), "sim_tracking": float(np.mean(st)),
    }


def _pick(rows, surface, speed, direction):
    for r in rows:
        if r["surface"] == surface and abs(r["speed"] - speed) < 1e-6 and r["direction"] == direction:
            return r
    raise KeyError((surface, speed, direction))


def steady_state_table(rows_by_drive: dict[str, list[dict]]) -> list[tuple[str, str, list[str]]]:
    """The steady-state table the identification is measured by: (row, recorded, [each drive's])."""
    def fwd(rows, s, v=0.1):
        r = _pick(rows, s, v, 0)
        return r["rec_current"][[0, 2]], r["sim_current"][[0, 2]]

    def rng(a):
        a = np.asarray(a)
        return f"{a.min():.2f}" if a.max() - a.min() < 0.005 else f"{a.min():.2f}-{a.max():.2f}"

    first = next(iter(rows_by_drive.values()))
    table = []
    for label, surfaces in (("table", ["table"]), ("brown", ["brown"]), ("gray / green", ["gray", "green"])):
        rec = np.concatenate([fwd(first, s)[0] for s in surfaces])
        sims = [rng(np.concatenate([fwd(rows, s)[1] for s in surfaces])) + " A" for rows in rows_by_drive.values()]
        table.append((f"forward 0.1 m/s, {label}", rng(rec) + " A", sims))
    rec = [fwd(first, "gray", v)[0].mean() for v in (0.1, 0.2, 0.3)]
    sims = [" / ".join(f"{fwd(rows, 'gray', v)[1].mean():.2f}" for v in (0.1, 0.2, 0.3)) + " A" for rows in rows_by_drive.values()]
    table.append(("forward on gray at 0.1 / 0.2 / 0.3 m/s", " / ".join(f"{x:.2f}" for x in rec) + " A", sims))
    idle = lambda rows, k: [_pick(rows, s, 0.1, 0)[k][1] for s in data.SURFACES]  # noqa: E731
    table.append(("idle motor (M2), forward 0.1 m/s, 4 surfaces", rng(idle(first, "rec_current")) + " A",
                  [rng(idle(rows, "sim_current")) + " A" for rows in rows_by_drive.values()]))
    side = lambda r, k: f"{r[k][1]:.2f} against {rng(r[k][[0, 2]])} A"  # noqa: E731
    table.append(("sideways 0.1 m/s, gray: M2 against M1/M3", side(_pick(first, "gray", 0.1, 90), "rec_current"),
                  [side(_pick(rows, "gray", 0.1, 90), "sim_current") for rows in rows_by_drive.values()]))
    trk = lambda rows, k: ", ".join(  # noqa: E731
        f"{100 * np.nanmean(_pick(rows, s, 0.1, 0)[k]):.0f} % ({s})" for s in ("gray", "brown", "table"))
    table.append(("motor speed over its set-point, forward 0.1 m/s", trk(first, "rec_tracking"),
                  [trk(rows, "sim_tracking") for rows in rows_by_drive.values()]))
    return table


def targets(rows_new: list[dict], rows_v1: list[dict]) -> list[dict]:
    """The identification's targets per surface, on the held-out runs: RMS errors of the steady current
    and velocity at most half of v1's; the current's change from 0.1 to 0.3 m/s (driven motors, per
    direction) inside the recordings' range over directions; steady tracking within 5 points."""
    out = []
    for s in data.SURFACES:
        new = [r for r in rows_new if r["surface"] == s and r["split"].startswith("heldout")]
        old = [r for r in rows_v1 if r["surface"] == s and r["split"].startswith("heldout")]
        a, b = surface_errors(new), surface_errors(old)
        row = {"surface": s, "runs": a["n"], "current_rms": a["current_rms"], "current_rms_v1": b["current_rms"],
               "velocity_rms": a["velocity_rms"], "velocity_rms_v1": b["velocity_rms"],
               "rec_tracking": a["rec_tracking"], "sim_tracking": a["sim_tracking"]}
        row["current_ok"] = a["current_rms"] <= 0.5 * b["current_rms"]
        row["velocity_ok"] = a["velocity_rms"] <= 0.5 * b["velocity_rms"]
        row["tracking_ok"] = abs(a["sim_tracking"] - a["rec_tracking"]) <= 0.05
        deltas = {}
        for r in rows_new:
            if r["surface"] == s and r["speed"] in (0.1, 0.3):
                on = r["driven"]
                deltas.setdefault(r["direction"], {})[r["speed"]] = (r["rec_current"][on].mean(), r["sim_current"][on].mean())
        pairs = [(d[0.3][0] - d[0.1][0], d[0.3][1] - d[0.1][1]) for d in deltas.values() if len(d) == 2]
        if pairs:
            rec_d, sim_d = np.array(pairs).T
            row["delta_rec_range"] = (float(rec_d.min()), float(rec_d.max()))
            row["delta_sim_range"] = (float(sim_d.min()), float(sim_d.max()))
            row["delta_ok"] = bool(np.all((sim_d >= rec_d.min()) & (sim_d <= rec_d.max())))
        out.append(row)
    return out


#: An identified drive's (v2 to v4) targets on each floor's held-out runs (the model README): RMS of the steady current and of the
#: steady motor velocity at most this share of v1's; tracking and body speed over set speed within
#: these points of the recording's; time to half the set-point within this many s; the first epoch's
#: mean current within this share of the recording's.
TARGETS = {"rms_share": 0.5, "tracking_points": 5.0, "body_points": 5.0, "t50_s": 0.030, "first_current_share": 0.25}


def floor_summary(rows: list[dict], surface: str) -> dict:
    """One drive on one floor's held-out runs: the figures of ``floors.md`` (None: no such runs)."""
    sel = [r for r in rows if r["surface"] == surface and r["split"].startswith("heldout")]
    if not sel:  # --quick: the forward and sideways runs only
        return None
    m = surface_errors(sel)
    share = lambda k: float(np.nanmean([r[k] / r["speed"] for r in sel]))  # noqa: E731
    return {"runs": m["n"], "current_rms": m["current_rms"], "velocity_rms": m["velocity_rms"],
            "rec_tracking": m["rec_tracking"], "sim_tracking": m["sim_tracking"],
            "rec_body": share("rec_body_speed"), "sim_body": share("sim_body_speed"),
            "rec_t50": float(np.nanmedian([r["rec_t50"] for r in sel])),
            "sim_t50": float(np.nanmedian([r["sim_t50"] for r in sel])),
            "rec_first_current": float(np.mean([r["rec_first_current"] for r in sel])),
            "sim_first_current": float(np.mean([r["sim_first_current"] for r in sel]))}


def floor_targets(new: dict, v1: dict) -> dict[str, bool]:
    """Which of ``TARGETS`` a drive's ``floor_summary`` meets, against v1's on the same floor."""
    return {
        "current": new["current_rms"] <= TARGETS["rms_share"] * v1["current_rms"],
        "velocity": new["velocity_rms"] <= TARGETS["rms_share"] * v1["velocity_rms"],
        "tracking": abs(new["sim_tracking"] - new["rec_tracking"]) * 100 <= TARGETS["tracking_points"],
        "body": abs(new["sim_body"] - new["rec_body"]) * 100 <= TARGETS["body_points"],
        "t50": abs(new["sim_t50"] - new["rec_t50"]) <= TARGETS["t50_s"],
        "first_current": abs(new["sim_first_current"] / new["rec_first_current"] - 1) <= TARGETS["first_current_share"],
    }


def floors_markdown(rows_by_drive: dict[str, list[dict]]) -> str:
    """``floors.md``: per floor, the held-out runs under every drive, then each identified drive's targets
    against v1's."""
    drives = list(rows_by_drive)
    names = " / ".join(drives)
    lines = ["# The held-out runs per floor (directions 45 mod 60 deg, 0.2 m/s, and all of green)", "",
             "Steady: mean over t >= 1.5 s. Current and velocity: RMS over runs and motors of sim minus recorded "
             "steady means. Tracking: steady motor velocity over set-point (driven motors); body: the camera's "
             "(sim's) steady body speed over the set speed; t50: median time for every driven motor to reach half "
             "its set-point; first epoch: mean current of the driven motors over the first 0.5 s.", "",
             f"| floor | runs | current RMS (A) {names} | velocity RMS (rad/s) {names} | tracking rec / {names} (%) "
             f"| body over set rec / {names} | t50 rec / {names} (s) | first-epoch current rec / {names} (A) |",
             "|---|---|---|---|---|---|---|---|"]
    summ = {d: {s: floor_summary(rows, s) for s in data.SURFACES} for d, rows in rows_by_drive.items()}
    floors = [s for s in data.SURFACES if summ[drives[0]][s] is not None]
    for s in floors:
        f = {d: summ[d][s] for d in drives}
        first = f[drives[0]]
        j = lambda k, fmt: " / ".join(format(f[d][k], fmt) for d in drives)  # noqa: E731
        lines.append(
            f"| {s} | {first['runs']} | {j('current_rms', '.3f')} | {j('velocity_rms', '.2f')} | "
            f"{100 * first['rec_tracking']:.1f} / " + " / ".join(f"{100 * f[d]['sim_tracking']:.1f}" for d in drives) + " | "
            f"{first['rec_body']:.2f} / {j('sim_body', '.2f')} | {first['rec_t50']:.3f} / {j('sim_t50', '.3f')} | "
            f"{first['rec_first_current']:.3f} / {j('sim_first_current', '.3f')} |")
    if "v1" in drives:
        for d in drives:
            if d in ("v0", "v1"):
                continue
            lines += ["", f"{d}'s targets on the held-out runs (met / missed, with the figure):", "",
                      "| floor | current RMS <= 0.5 v1 | velocity RMS <= 0.5 v1 | tracking within 5 points | "
                      "body within 5 points | t50 within 30 ms | first-epoch current within 25 % |",
                      "|---|---|---|---|---|---|---|"]
            for s in floors:
                n, o = summ[d][s], summ["v1"][s]
                ok = floor_targets(n, o)
                w = lambda k: "met" if ok[k] else "**missed**"  # noqa: E731
                lines.append(
                    f"| {s} | {n['current_rms'] / o['current_rms']:.2f} v1 ({w('current')}) | "
                    f"{n['velocity_rms'] / o['velocity_rms']:.2f} v1 ({w('velocity')}) | "
                    f"{100 * (n['sim_tracking'] - n['rec_tracking']):+.1f} ({w('tracking')}) | "
                    f"{100 * (n['sim_body'] - n['rec_body']):+.1f} ({w('body')}) | "
                    f"{1000 * (n['sim_t50'] - n['rec_t50']):+.0f} ms ({w('t50')}) | "
                    f"{100 * (n['sim_first_current'] / n['rec_first_current'] - 1):+.0f} % ({w('first_current')}) |")
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, rows_by_drive: dict, traces_by_drive: dict, spins: dict, plots: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    drives = list(rows_by_drive)
    for d, rows in rows_by_drive.items():
        with open(out / f"runs_{d}.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["name", "surface", "speed", "direction", "split", "motor", "setpoint", "rec_current",
                        "sim_current", "rec_velocity", "sim_velocity"])
            for r in rows:
                for m in range(3):
                    w.writerow([r["name"], r["surface"], r["speed"], r["direction"], r["split"], m + 1,
                                f"{r['setpoint'][m]:.4g}", f"{r['rec_current'][m]:.4f}", f"{r['sim_current'][m]:.4f}",
                                f"{r['rec_velocity'][m]:.3f}", f"{r['sim_velocity'][m]:.3f}"])
    lines = ["# The steady-state table (steady: mean over t >= 1.5 s; driven motors)", "",
             "| run (driven motors) | recorded | " + " | ".join(f"{d} (replayed)" for d in drives) + " |",
             "|---|---|" + "---|" * len(drives)]
    for label, rec, sims in steady_state_table(rows_by_drive):
        lines.append(f"| {label} | {rec} | " + " | ".join(sims) + " |")
    (out / "table.md").write_text("\n".join(lines) + "\n")

    e = ["# Errors, sim minus recorded", "",
         "Steady current and velocity: RMS over runs and the three motors of the steady means (t >= 1.5 s);",
         "series: mean over runs of the whole run's RMS motor-velocity error; tracking: mean steady",
         "velocity over set-point of the driven motors; t50: time for every driven motor to reach half",
         "its set-point from the command (median over runs); body: steady camera / sim speed over set.", ""]
    summary = {}
    for d, rows in rows_by_drive.items():
        e += [f"## {d}", "", "| surface | split | runs | current RMS (A) | velocity RMS (rad/s) | series velocity RMS (rad/s) "
              "| tracking rec / sim | t50 rec / sim (s) | body speed rec / sim (share of set) |", "|---|---|---|---|---|---|---|---|---|"]
        summary[d] = {}
        for s in data.SURFACES:
            for split in ("all", "train", "heldout"):
                sel = [r for r in rows if r["surface"] == s and (split == "all" or r["split"].startswith(split))]
                if not sel:
                    continue
                m = surface_errors(sel)
                summary[d][f"{s}/{split}"] = m
                t50 = (np.nanmedian([r["rec_t50"] for r in sel]), np.nanmedian([r["sim_t50"] for r in sel]))
                body = (np.nanmean([r["rec_body_speed"] / r["speed"] for r in sel]),
                        np.nanmean([r["sim_body_speed"] / r["speed"] for r in sel]))
                e.append(f"| {s} | {split} | {m['n']} | {m['current_rms']:.3f} | {m['velocity_rms']:.2f} | "
                         f"{m['series_velocity_rms']:.2f} | {100 * m['rec_tracking']:.1f} / {100 * m['sim_tracking']:.1f} % | "
                         f"{t50[0]:.3f} / {t50[1]:.3f} | {body[0]:.2f} / {body[1]:.2f} |")
        e.append("")
        e += ["Spin transients (all motors at one set speed; delay to half the change, peak mean current in 0.6 s):", "",
              "| file | change (rad/s) | delay rec / sim (s) | peak current rec / sim (A) |", "|---|---|---|---|"]
        for name, (rec_tr, sim_tr) in spins[d].items():
            for a, b in zip(rec_tr, sim_tr):
                e.append(f"| {name} | {a['from']:.0f} -> {a['to']:.0f} | {a['delay_half']:.3f} / {b['delay_half']:.3f} | "
                         f"{a['peak_current']:.2f} / {b['peak_current']:.2f} |")
        e.append("")
    if "v1" in rows_by_drive:
        for d in drives:
            if d in ("v1", "v0"):
                continue
            e += [f"## {d} against v1 on the held-out runs", "",
                  "| surface | runs | current RMS (A) / v1 | velocity RMS (rad/s) / v1 | tracking rec / sim | "
                  "0.1 -> 0.3 m/s current change, rec range / sim range (A) |", "|---|---|---|---|---|---|"]
            for t in targets(rows_by_drive[d], rows_by_drive["v1"]):
                ok = lambda k: "yes" if t.get(k) else "no"  # noqa: E731
                delta = (f"{t['delta_rec_range'][0]:+.2f}..{t['delta_rec_range'][1]:+.2f} / "
                         f"{t['delta_sim_range'][0]:+.2f}..{t['delta_sim_range'][1]:+.2f} ({ok('delta_ok')})"
                         if "delta_ok" in t else "(0.1 m/s only)")
                e.append(f"| {t['surface']} | {t['runs']} | {t['current_rms']:.3f} / {t['current_rms_v1']:.3f} "
                         f"({ok('current_ok')}) | {t['velocity_rms']:.2f} / {t['velocity_rms_v1']:.2f} ({ok('velocity_ok')}) | "
                         f"{100 * t['rec_tracking']:.1f} / {100 * t['sim_tracking']:.1f} % ({ok('tracking_ok')}) | {delta} |")
            e.append("")
    (out / "errors.md").write_text("\n".join(e) + "\n")
    (out / "floors.md").write_text(floors_markdown(rows_by_drive))
    (out / "summary.json").write_text(json.dumps({"errors": summary, "versions": library_versions()}, indent=1))
    if plots:
        from benchmarks.identify import plots as p
        for d in drives:
            p.plot_forward(out / f"{d}_forward.png", d, traces_by_drive[d])
            p.plot_directions(out / f"{d}_directions.png", d, rows_by_drive[d])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.identify", description=__doc__.splitlines()[0])
    parser.add_argument("--drive", nargs="+", default=["v4", "v3", "v2", "v1", "v0"],
                        help='drive presets to replay; "fit": the constants of --fit')
    parser.add_argument("--fit", type=Path, default=OUT / "fit.json", help="benchmarks.identify.fit's output")
    parser.add_argument("--quick", action="store_true", help="the forward runs and one spin file only")
    parser.add_argument("--no-plots", action="store_true", help="no <drive>_forward.png and <drive>_directions.png")
    parser.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    args = parser.parse_args(argv)
    recordings = [r for s in data.SURFACES for r in data.load_surface(s)
                  if not args.quick or r.direction_deg in (0, 90)]
    spin_names = data.SPIN_FILES[:1] if args.quick else data.SPIN_FILES
    rows_by_drive, traces_by_drive, spins = {}, {}, {}
    for d in args.drive:
        drive_of = drive_for(d, args.fit)
        rows_by_drive[d], traces_by_drive[d] = replay_all(drive_of, recordings)
        spins[d] = {}
        env = replay.make_env(drive_of("unknown"))
        for name in spin_names:
            rec = data.load_spin(name)
            tr = replay.replay(rec, env=env)
            spins[d][name] = (compare.spin_transients(rec.t, rec.velocity, rec.current, rec.setpoint),
                              compare.spin_transients(tr.t, tr.velocity, tr.current, rec.setpoint))
    write_outputs(args.out, rows_by_drive, traces_by_drive, spins, plots=not args.no_plots)
    print((args.out / "table.md").read_text())
    print((args.out / "errors.md").read_text())
    print((args.out / "floors.md").read_text())


if __name__ == "__main__":
    main()
