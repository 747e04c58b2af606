"""python -m benchmarks.paper: every figure's --quick run end to end, its files, determinism, resume, replot."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.paper import analysis, cli, config
from benchmarks.common import read_csv
from benchmarks.paper.runs import BaseRun, FailureRun, files

SEEDS = config.QUICK["seeds"]
STEPS = int(config.QUICK["minutes"] * config.STEPS_PER_MIN)
AFTER = int(config.QUICK["after_min"] * config.STEPS_PER_MIN)
CHANNELS = ["bumper", "M1", "M2", "M3", "accel_x", "accel_y", "accel_z"] + [f"IR{i}" for i in range(1, 10)]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "quick"
    result = cli.main(["all", "--quick", "--out", str(out), "--no-progress"])
    return out, result


def _png_ok(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 50, f"{path} looks blank"


def test_quick_writes_every_figure_with_its_data(quick):
    out, result = quick
    for fig in config.FIGURES:
        _png_ok(out / f"{fig}.png")
        data = json.loads((out / f"{fig}.json").read_text())
        assert {"config", "versions"} <= set(data)
    fig4 = json.loads((out / "fig4.json").read_text())
    assert set(fig4["curves"]) == set(config.METRICS)
    for m in config.METRICS:
        for p in analysis.PANELS:
            c = fig4["curves"][m][p]
            assert len(c["mean"]) == len(fig4["curves"][m]["epoch_end"]) and all(
                lo <= mid + 1e-12 for lo, mid in zip(c["low"], c["mean"]) if mid is not None)  # null: no data yet
        for q in ("collision_rate", "motor_current"):
            e = fig4["values"][m]["last"][q]
            assert e["n"] == SEEDS and e["low"] <= e["mean"] <= e["high"] and len(e["per_seed"]) == SEEDS
    assert set(fig4["claim_i"]) == {"collision_rate", "motor_current"}
    assert fig4["claim_i"]["collision_rate"]["seeds"] == SEEDS

    fig5 = json.loads((out / "fig5.json").read_text())
    assert fig5["channels"] == CHANNELS
    for label, seq in config.FIG5_SEQUENCES.items():
        r = np.array(fig5["mean_r"][label])
        assert r.shape == (len(seq), 16) and np.all(np.abs(r) <= 1 + 1e-9)
    assert set(fig5["claim_ii"]["forward x3"]) >= {"top_channels", "top_ir", "front_ir", "rear_ir"}

    fig6 = json.loads((out / "fig6.json").read_text())
    assert set(fig6["curves"]) == {"3", "10"}
    assert set(fig6["claim_iii"]["collision_rate"]) >= {"levels_3", "levels_10", "difference_10_minus_3"}

    fig7 = json.loads((out / "fig7.json").read_text())
    assert set(fig7["r"]) == set(config.FIG7_SEQUENCES)
    assert fig7["record_epoch"][0] == 0 and fig7["record_epoch"][-1] == AFTER
    assert set(fig7["claim_iv"]["abs_r_IR1"]["all forward"]) >= {"before", "during", "after"}
    assert set(fig7["claim_iv"]["behaviour"]["collision_rate"]) == {"before", "during", "after"}

    fig3 = json.loads((out / "fig3.json").read_text())
    assert set(fig3["windows"]) == {"early", "late"} and fig3["arena_size"] == [1.5, 0.9]

    md = (out / "claims.md").read_text()
    for tag in ("| (i) |", "| (ii) |", "| (iii) |", "| (iv) |"):
        assert tag in md
    assert set(json.loads((out / "claims.json").read_text())["claims"]) == {"i", "ii", "iii", "iv"}
    assert set(result["claims"]["claims"]) == {"i", "ii", "iii", "iv"}


def test_run_files_hold_the_per_epoch_data(quick):
    out, _ = quick
    run = BaseRun("correlation", "raw", 0, STEPS)
    f = files(run, out)
    e = read_csv(f["csv"])
    assert list(e)[:4] == ["epoch", "action", "branch", "n_similar"] and list(e)[-16:] == CHANNELS
    assert {"x_position", "y_position", "yaw", "utility", "utility_terms.bumper"} <= set(e)
    np.testing.assert_array_equal(e["epoch"], np.arange(STEPS))
    assert set(np.unique(e["action"])) <= {0, 1, 2, 3} and set(np.unique(e["bumper"])) <= {0.0, 1.0}
    np.testing.assert_allclose(-e["utility_terms.bumper"], e["bumper"])  # raw bumper = what the agent saw
    rec = json.loads(f["json"].read_text())
    assert rec["complete"] and rec["config"] == run.config() and "mujoco" in rec["versions"]
    assert set(rec["final_correlations"]) == set(config.SAVED_SEQUENCES) and f["agent"].exists()
    q = read_csv(files(BaseRun("correlation", "ir3", 0, STEPS), out)["csv"])
    assert set(np.unique(np.column_stack([q[f"IR{i}"] for i in range(1, 10)]))) <= {0.0, 1.0, 2.0}
    fr = FailureRun(0, STEPS, AFTER, config.QUICK["fail_start_min"] * 60, config.QUICK["fail_end_min"] * 60, 10)
    ff = files(fr, out)
    fe = read_csv(ff["csv"])
    fs, fend = (int(config.QUICK[k] * config.STEPS_PER_MIN) for k in ("fail_start_min", "fail_end_min"))
    expected = np.zeros(AFTER)
    expected[fs:fend] = 1
    np.testing.assert_array_equal(fe["sensor_failure"], expected)
    trace = read_csv(ff["trace"])
    assert len(trace["epoch"]) == AFTER // 10 + 1
    assert sum(k.startswith("r_IR1__") for k in trace) == 1 + 2 + 3 + 4


def test_fixed_seed_rerun_gives_identical_data(quick, tmp_path):
    out, _ = quick
    cli.main(["fig7", "--quick", "--seeds", "1", "--out", str(tmp_path), "--no-progress"])
    fr = FailureRun(0, STEPS, AFTER, config.QUICK["fail_start_min"] * 60, config.QUICK["fail_end_min"] * 60, 10)
    for run in (fr.base, fr):
        a, b = files(run, out), files(run, tmp_path)
        for key in ("csv", "trace"):
            if key in a:
                assert a[key].read_bytes() == b[key].read_bytes(), (run.name, key)
        ra, rb = (json.loads(p["json"].read_text()) for p in (a, b))
        assert ra.get("final_correlations") == rb.get("final_correlations")


def test_rerun_skips_complete_runs_and_redoes_a_missing_one(quick, capsys):
    out, _ = quick
    runs = out / "runs"
    before = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    n = 3 * SEEDS + 2 * SEEDS + SEEDS  # fig4, fig6, fig7 (fig3 and fig5 share fig4's correlation runs)
    cli.main(["all", "--quick", "--out", str(out), "--no-progress"])
    assert f"{n} runs: {n} complete (skipped), 0 to run" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in runs.iterdir()} == before
    (runs / f"{BaseRun('exact', 'raw', 1, STEPS).name}.json").unlink()  # an interrupted run
    cli.main(["fig4", "--quick", "--out", str(out), "--no-progress"])
    assert f"{3 * SEEDS} runs: {3 * SEEDS - 1} complete (skipped), 1 to run" in capsys.readouterr().out
    after = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    changed = {k for k in after if after[k] != before.get(k)}
    assert changed == {f"{BaseRun('exact', 'raw', 1, STEPS).name}.{ext}" for ext in ("csv", "json")}


def test_replot_redraws_from_saved_data_only(quick, capsys):
    out, _ = quick
    runs = out / "runs"
    before = {p.name: p.stat().st_mtime_ns for p in runs.iterdir()}
    for fig in config.FIGURES:
        (out / f"{fig}.png").unlink()
    cli.main(["all", "--quick", "--out", str(out), "--replot"])
    assert "to run" not in capsys.readouterr().out
    for fig in config.FIGURES:
        _png_ok(out / f"{fig}.png")
    assert {p.name: p.stat().st_mtime_ns for p in runs.iterdir()} == before


def test_replot_without_data_says_what_to_do(tmp_path):
    with pytest.raises(FileNotFoundError, match="run it first"):
        cli.main(["fig4", "--quick", "--out", str(tmp_path), "--replot"])


# ------------------------------------------------------------------------------------ the formulas
def test_behaviour_and_trailing_window_by_hand():
    epochs = {"action": np.array([0, 0, 3, 3, 1]), "utility_terms.bumper": np.array([0, -1, -1, 0, 0.0]),
              "utility_terms.motor_avg": -0.2 * np.array([0.9, 1.2, 0.6, 0.9, 1.5]),
              "n_similar": np.array([0, 10, 20, 30, 40])}
    b = analysis.behaviour(epochs)
    np.testing.assert_allclose(b["motor_current"], [0.3, 0.4, 0.2, 0.3, 0.5])  # mean of three motors
    np.testing.assert_array_equal(b["collision_rate"], [0, 1, 1, 0, 0])
    assert math.isnan(b["turning_rate"][0])
    np.testing.assert_array_equal(b["turning_rate"][1:], [0, 1, 0, 1])
    # window 2: [nan], [nan, 0], [0, 1], [1, 0], [0, 1]; nan left out
    assert math.isnan(analysis.trailing(b["turning_rate"], 2)[0])
    np.testing.assert_allclose(analysis.trailing(b["turning_rate"], 2)[1:], [0, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(analysis.trailing(b["n_similar"], 3), [0, 5, 10, 20, 30])


def test_mean_ci_is_the_student_t_interval():
    e = analysis.mean_ci([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * np.std([1, 2, 3, 4], ddof=1) / 2  # t(0.975, 3) * s / sqrt(4)
    assert e["mean"] == 2.5 and e["low"] == pytest.approx(2.5 - half) and e["high"] == pytest.approx(2.5 + half)
    assert math.isnan(analysis.mean_ci([1.0])["low"])


def test_sequences_are_most_recent_first():
    # "forward, then forward, then right": right is the latest movement, so it comes first
    assert config.FIG5_SEQUENCES["forward, forward, right"] == ("right", "forward", "forward")
    assert config.FRONT_IR == ("IR1", "IR2", "IR9") and config.REAR_IR == ("IR5", "IR6")


def test_env_option_sets_the_runs_env_and_its_own_folder():
    default = cli.parse_args(["fig4"])
    assert default.env_id == "RobotinoBox-v2" and default.out == Path("results/paper")
    v0 = cli.parse_args(["fig4", "--env", "RobotinoBox-v0"])
    assert v0.env_id == "RobotinoBox-v0" and v0.out == Path("results/paper-RobotinoBox-v0")
    assert cli.parse_args(["fig4", "--env", "RobotinoBox-v0", "--out", "x"]).out == Path("x")
    run = BaseRun("correlation", "raw", 0, 10, "RobotinoBox-v0")
    assert run.config()["env_id"] == "RobotinoBox-v0"
    assert BaseRun("correlation", "raw", 0, 10).config()["env_id"] == "RobotinoBox-v2"
    fail = FailureRun(0, 10, 20, 1.0, 2.0, 5, "RobotinoBox-v0")
    assert fail.base.env_id == "RobotinoBox-v0" and fail.config()["env_id"] == "RobotinoBox-v0"


@pytest.mark.parametrize("argv, says", [
    (["fig4", "--first-seed", "-2"], "--first-seed must be at least 0"),
    (["fig4", "--env", "Foo-v0"], "not a registered Gymnasium env"),
    (["weighting", "--first-seed", "-1"], "--first-seed must be at least 0"),
])
def test_bad_arguments_fail_before_any_run(argv, says, capsys):
    """Each is refused by the command line, not by every run one after the other."""
    parse = cli.parse_weighting if argv[0] == "weighting" else cli.parse_args
    with pytest.raises(SystemExit):
        parse(argv)
    assert says in capsys.readouterr().err


def test_claims_side_by_side_put_each_folders_rows_in_its_own_column(tmp_path):
    """claims_versus.md: one row per (claim, quantity) of any folder, a column per folder holding that
    folder's claims.md value and check, "-" where a folder lacks the row (here: a copy without Fig. 7)."""
    import shutil

    from benchmarks.paper.cli import claim_rows, write_claims_side_by_side

    full = Path(__file__).resolve().parents[1] / "assets" / "data" / "paper-v1"
    part = tmp_path / "part"
    part.mkdir()
    for f in full.glob("fig*.json"):
        if f.name != "fig7.json":
            shutil.copy(f, part / f.name)
    text = write_claims_side_by_side([full, part], tmp_path / "versus.md")
    assert (tmp_path / "versus.md").read_text() == text
    lines = [line for line in text.splitlines() if line.startswith("| (")]
    _, rows, _ = claim_rows(full)
    assert len(lines) == len(rows)  # every row of the full folder, once
    esc = lambda text: text.replace("|", "\\|")  # noqa: E731  (a table cell's |r|)
    for line, (claim, quantity, value, check) in zip(lines, rows):
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        assert cells[:3] == [claim, esc(quantity), esc(f"{value}; {check}")]
        assert cells[3] == ("-" if claim == "(iv)" else esc(f"{value}; {check}"))
    with pytest.raises(FileNotFoundError, match="no figN.json"):
        write_claims_side_by_side([full, tmp_path / "empty"], tmp_path / "x.md")


def test_the_paper_page_claims_table_is_the_committed_records():
    """docs/paper.md ("Reproducing the paper"): the v1 / v2 / v3 / v4 claims table is headline_table of the
    committed assets/data/paper-v1 to paper-v4, and its cells are those records' numbers."""
    from benchmarks.paper.cli import headline_table

    root = Path(__file__).resolve().parents[1]
    page = (root / "docs" / "paper.md").read_text()
    block = page.split("<!-- paper-claims -->\n", 1)[1].split("<!-- /paper-claims -->", 1)[0]
    folders = [root / "assets" / "data" / f"paper-{v}" for v in ("v1", "v2", "v3", "v4")]
    assert block == headline_table(folders)
    v2 = json.loads((folders[1] / "claims.json").read_text())["claims"]["i"]["values"]["correlation"]["last"]
    row = next(line for line in block.splitlines() if line.startswith("| (i) collision rate, correlation, last"))
    assert row.split(" | ")[2].startswith(f"{v2['collision_rate']['mean']:.3f} [{v2['collision_rate']['low']:.3f}, ")
