"""docs/results.md and docs/performance.md are what ``python -m benchmarks.docs_tables`` writes from the
committed records: the check passes on the tree, a number changed in a copy of a record makes it fail
naming the page it lands on, cells of the pages equal the numbers of the records they name (read here
from the JSON, not through the generator), the pages tell no story of their making, and a record git
does not track stays off the pages.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from benchmarks import docs_tables
from test_no_story import story

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "assets" / "data"
DOCS = ROOT / "docs"


def table_under(text: str, heading: str) -> list[dict[str, str]]:
    """The rows (header -> cell) of the first table after the line that starts with ``heading``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(heading))
    first = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("|"))
    rows = []
    for line in lines[first:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip().replace(r"\|", "|") for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])])
    head, body = rows[0], rows[2:]
    return [dict(zip(head, r)) for r in body]


@pytest.fixture(scope="module")
def records_copy(tmp_path_factory) -> Path:
    """The tracked records the pages read, copied (the runs of the comparison and the raw recordings left out)."""
    out = subprocess.run(["git", "-C", str(RECORDS), "ls-files", "-z"], capture_output=True)
    names = [n for n in out.stdout.decode().split("\0") if n] if out.returncode == 0 else [
        p.relative_to(RECORDS).as_posix() for p in RECORDS.rglob("*") if p.is_file()]
    skip = re.compile(r"^(compare-[^/]+/runs/|wheel-slippage/|gym_recipes/)|\.png$")
    root = tmp_path_factory.mktemp("records")
    for name in names:
        if not skip.search(name):
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(RECORDS / name, root / name)
    return root


def test_the_pages_match_the_committed_records(capsys):
    assert docs_tables.main(["--check"]) == 0, capsys.readouterr().out


@pytest.mark.parametrize("record, plant, page", [
    ("compare-v1/summary.json",
     lambda d: d["groups"][0]["checkpoints"]["50000"]["trailing"]["collision_rate"].update(iqm=0.125), "results.md"),
    ("speed/ab.json", lambda d: d["results"][0].update(ratio=1.25), "performance.md"),
])
def test_a_changed_record_fails_the_check_naming_its_page(records_copy, monkeypatch, capsys, record, plant, page):
    monkeypatch.setattr(docs_tables, "RECORDS", records_copy)
    path = records_copy / record
    original = path.read_bytes()
    try:
        assert docs_tables.main(["--check"]) == 0, capsys.readouterr().out  # the copy gives the same pages
        capsys.readouterr()
        data = json.loads(original)
        plant(data)
        path.write_text(json.dumps(data))
        assert docs_tables.main(["--check"]) == 1
        said = capsys.readouterr().out
        other = ({"results.md", "performance.md"} - {page}).pop()
        assert f"docs/{page}" in said and f"docs/{other}" not in said, said
    finally:
        path.write_bytes(original)


def test_cells_equal_the_numbers_of_their_records():
    results = (DOCS / "results.md").read_text()
    summary = json.loads((RECORDS / "compare-v1" / "summary.json").read_text())
    rows = table_under(results, "### `compare-v1`: RobotinoBox-v1")
    # the correlation eSMC's, and one that the later comparison (compare-v1-rerun) does not share
    for agent, hp, shown in (("esmc", "paper", "0.025 [0.020, 0.027]"), ("dqn", "zoo", "0.002 [0.001, 0.005]")):
        group = next(g for g in summary["groups"] if (g["agent"], g["input"], g["hyperparams"]) == (agent, "plain", hp))
        e = group["checkpoints"]["50000"]["trailing"]["collision_rate"]
        row = [r for r in rows if (r["agent"], r["input"], r["hyperparams"]) == (agent, "plain", hp)]
        assert len(row) == 1, rows
        assert row[0]["collision @50,000 (window)"] == f"{e['iqm']:.3f} [{e['low']:.3f}, {e['high']:.3f}]" == shown

    performance = (DOCS / "performance.md").read_text()
    ab = json.loads((RECORDS / "speed" / "ab.json").read_text())
    r = ab["results"][0]
    rows = [x for x in table_under(performance, "### `assets/data/speed/ab.json`") if x["figure"].startswith(r["figure"] + ":")]
    assert len(rows) == 1, table_under(performance, "### `assets/data/speed/ab.json`")
    row = rows[0]
    assert row["value"] == f"{r['this_epochs_per_s']:.1f} / {r['against_epochs_per_s']:.1f} (x{r['ratio']:.3f})"
    assert row["commit"] == ab["commits"]["this"] and row["date"] == ab["machine"]["date"] and row["command"] == "-"


def test_the_pages_tell_no_story():
    for page in docs_tables.PAGES:
        assert story((DOCS / page).read_text()) == [], page


def test_only_records_git_tracks_count(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("no git")
    for name in ("paper-a/claims.json", "paper-b/claims.json"):
        (tmp_path / name).parent.mkdir()
        (tmp_path / name).write_text("{}")
    assert docs_tables.Records(tmp_path).glob("paper-*/claims.json") == [tmp_path / "paper-a/claims.json",
                                                                         tmp_path / "paper-b/claims.json"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "add", "paper-a/claims.json"], check=True)
    records = docs_tables.Records(tmp_path)
    assert records.glob("paper-*/claims.json") == [tmp_path / "paper-a/claims.json"]
    assert not records.has(tmp_path / "paper-b/claims.json")


def test_a_merged_convergence_record_shows_each_part_with_its_own_epochs_and_command(tmp_path):
    """A v2_checks record joined with --merge: each floor under the last part that ran it (whose figures
    the merge kept), each part with its own epochs and command, and the merge command after them."""
    row = lambda w: {"timesteps": {"0.004": {"worst_free": w, "worst_box": 1.0}}}  # noqa: E731
    part = lambda surfaces, epochs, out: {"drive": "v4", "surfaces": surfaces, "timesteps": None,  # noqa: E731
                                          "reference": 0.00025, "seeds": [0, 1, 2], "epochs": epochs, "box_epochs": 200,
                                          "speed_timesteps": [], "out": out}
    first, second = part(["brown", "gray"], 400, "results/a.json"), part(["gray"], 1600, "results/b.json")
    rec = {"config": first, "configs": [first, second], "tolerance_percent": {"free": 3.0, "box": 5.0},
           "floors": {"brown": row(1.5), "gray": row(2.5)}, "versions": {}}
    (tmp_path / "identify").mkdir()
    (tmp_path / "identify" / "v4_checks.json").write_text(json.dumps(rec))
    text = "\n".join(docs_tables.identify_section(tmp_path / "identify", docs_tables.Records(tmp_path)))
    brown, gray = text.index("brown: on a free floor"), text.index("gray: on a free floor")
    assert text.count("| gray |") == 1 and brown < text.index("| brown |") < gray < text.index("| gray |")
    assert "over 400 random actions" in text[brown:gray] and "over 1600 random actions" in text[gray:]
    assert "--surfaces brown --speed-timesteps --out results/a.json" in text
    assert "--surfaces gray --epochs 1600 --speed-timesteps --out results/b.json" in text
    assert ("python -m benchmarks.identify.v2_checks --drive v4 --merge results/a.json results/b.json "
            "--out assets/data/identify/v4_checks.json") in text
