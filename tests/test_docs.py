"""The docs' facts that the Sphinx build does not check, read from docs/ without Sphinx.

CI builds the docs (``.ci/run``) only after the tests, so these checks need nothing but the source:
every page is reachable through the toctrees from the index, every ``{include}`` target exists, every
``python -m X`` shown in a bash block names a module that runs (a package with a ``__main__``, or a
module with a ``__name__ == "__main__"`` block), and the RobotinoBox page's Arguments table lists
exactly the parameters of ``RobotinoBoxEnv.__init__``, with their defaults. Each check is shown to
find a planted case (``test_the_checks_find_what_they_look_for``).
"""

from __future__ import annotations

import ast
import importlib.machinery
import importlib.util
import inspect
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PROJECT = ("robotino_env", "esmc_agent", "benchmarks")
#: Tools a page may name that the test command's environment need not hold (where they are absent,
#: their commands are not checked): the docs' tools are installed after the tests (``.ci/run``).
OPTIONAL = {"sphinx": "docs/requirements.txt", "rl_zoo3": "the zoo extra"}

_FENCE = re.compile(r"^(`{3,}|~{3,})\s*(\{[\w-]+\}|[\w-]*)\s*(.*)$")
_MODULE = re.compile(r"\bpython3?\s+-m\s+([A-Za-z_][\w.]*)")


def pages(docs: Path = DOCS) -> dict[str, str]:
    """Every Markdown page under docs/, by its path relative to docs/ without ".md"."""
    return {p.relative_to(docs).with_suffix("").as_posix(): p.read_text(encoding="utf-8")
            for p in sorted(docs.rglob("*.md")) if "_build" not in p.relative_to(docs).parts}


def fenced_blocks(text: str) -> list[tuple[str, str, list[str]]]:
    """(kind, argument, body lines) of each fenced block: kind "{toctree}", "{include}", "bash", ..."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = _FENCE.match(lines[i].strip())
        if not m:
            i += 1
            continue
        fence, kind, arg = m.groups()
        body, i = [], i + 1
        while i < len(lines) and lines[i].strip() != fence:
            body.append(lines[i])
            i += 1
        blocks.append((kind, arg.strip(), body))
        i += 1
    return blocks


def _resolve(page: str, target: str) -> str:
    base = Path(page).parent
    path = Path(target.lstrip("/")) if target.startswith("/") else base / target
    parts: list[str] = []
    for part in path.with_suffix("").parts if path.suffix == ".md" else path.parts:
        if part == "..":
            parts = parts[:-1]
        elif part != ".":
            parts.append(part)
    return "/".join(parts)


def toctree_entries(page: str, text: str) -> list[str]:
    """The pages a page's toctrees name, as keys of :func:`pages`."""
    out = []
    for kind, _, body in fenced_blocks(text):
        if kind != "{toctree}":
            continue
        for line in body:
            entry = line.strip()
            if not entry or entry.startswith(":"):
                continue
            target = re.search(r"<(.+)>$", entry)
            out.append(_resolve(page, target.group(1) if target else entry))
    return out


def toctree_problems(all_pages: dict[str, str], root: str = "index") -> list[str]:
    """Pages no toctree reaches from the root, and toctree entries that name no page."""
    problems, seen, todo = [], {root}, [root]
    while todo:
        page = todo.pop()
        for entry in toctree_entries(page, all_pages[page]):
            if entry not in all_pages:
                problems.append(f"{page}.md: the toctree names {entry}, which is no page")
            elif entry not in seen:
                seen.add(entry)
                todo.append(entry)
    problems += [f"{p}.md is in no toctree reached from {root}.md" for p in sorted(set(all_pages) - seen)]
    return problems


def missing_includes(all_pages: dict[str, str], docs: Path = DOCS) -> list[str]:
    """``{include}`` targets that are not files, relative to their page."""
    return [f"{page}.md includes {arg}, which is not a file" for page, text in all_pages.items()
            for kind, arg, _ in fenced_blocks(text)
            if kind == "{include}" and not (docs / Path(page).parent / arg).is_file()]


def bash_modules(text: str) -> list[str]:
    """The X of every ``python -m X`` in the page's bash blocks."""
    out = []
    for kind, _, body in fenced_blocks(text):
        if kind in ("bash", "sh", "shell", "console"):
            joined = "\n".join(body).replace("\\\n", " ")
            for line in joined.splitlines():
                out += _MODULE.findall(line.split(" # ")[0] if not line.lstrip().startswith("#") else "")
    return out


def module_problem(name: str) -> str | None:
    """Why ``python -m name`` would not run here, or None; found without importing anything."""
    top, *rest = name.split(".")
    spec = importlib.util.find_spec(top)
    if spec is None:
        return None if top in OPTIONAL else f"{name}: no module {top}"
    for i in range(len(rest)):
        path = spec.submodule_search_locations
        full = ".".join([top, *rest[: i + 1]])
        spec = None if path is None else importlib.machinery.PathFinder.find_spec(full, list(path))
        if spec is None:
            return f"{name}: no module {full}"
    if spec.submodule_search_locations is not None:  # a package runs its __main__
        main = importlib.machinery.PathFinder.find_spec(f"{name}.__main__", list(spec.submodule_search_locations))
        return None if main is not None else f"{name}: a package without __main__"
    origin = spec.origin or ""
    if origin.endswith(".py") and not re.search(r"__name__\s*==\s*['\"]__main__['\"]", Path(origin).read_text()):
        return f"{name}: {origin} has no `if __name__ == \"__main__\"` block, so python -m runs nothing"
    return None


def argument_rows(text: str, section: str = "Arguments") -> list[tuple[str, str]]:
    """(argument, default) of each row of the table under the page's "## Arguments" heading."""
    body = re.search(rf"^## {section}\s*$(.*?)(?=^## |\Z)", text, re.S | re.M)
    rows = [] if body is None else [line for line in body.group(1).splitlines() if line.startswith("|")]
    out = []
    for line in rows[2:]:  # the header and its rule
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        out.append((cells[0].strip("`"), cells[1].strip("`") if len(cells) > 1 else ""))
    return out


def argument_problems(rows: list[tuple[str, str]], fn) -> list[str]:
    """Differences between a table's arguments and defaults and ``fn``'s signature (self left out)."""
    params = {n: p for n, p in inspect.signature(fn).parameters.items() if n != "self"}
    names = [n for n, _ in rows]
    problems = [f"{n}: listed {names.count(n)} times" for n in sorted(set(names)) if names.count(n) > 1]
    problems += [f"{n}: a parameter the table lacks" for n in params if n not in names]
    problems += [f"{n}: in the table, not a parameter" for n in names if n not in params]
    for name, default in rows:
        if name not in params:
            continue
        if params[name].default is inspect.Parameter.empty:
            if default not in ("", "required"):
                problems.append(f"{name}: required in the code, default {default} in the table")
            continue
        try:
            value = ast.literal_eval(default)
        except (ValueError, SyntaxError):
            problems.append(f"{name}: default {default!r} in the table is not a Python literal")
            continue
        if value != params[name].default:
            problems.append(f"{name}: default {default} in the table, {params[name].default!r} in the code")
    return problems


# ---------------------------------------------------------------------------------------------- tests
def test_every_page_is_in_a_toctree():
    assert toctree_problems(pages()) == []


def test_every_include_exists():
    assert missing_includes(pages()) == []


def test_every_python_m_in_a_bash_block_runs():
    found = {m for text in pages().values() for m in bash_modules(text)}
    assert any(m.split(".")[0] in PROJECT for m in found)  # the pages do show commands
    assert [p for m in sorted(found) if (p := module_problem(m))] == []


def test_the_arguments_table_is_the_constructor():
    from robotino_env.box import RobotinoBoxEnv

    rows = argument_rows(pages()["envs/robotinobox"])
    assert rows, "envs/robotinobox.md has no Arguments table"
    assert argument_problems(rows, RobotinoBoxEnv.__init__) == []


def test_the_checks_find_what_they_look_for(tmp_path):
    """Each check on a planted case: an orphan page, a missing include, a module that does not run,
    an argument too many, one missing, a wrong default."""
    site = {
        "index": "```{toctree}\n:maxdepth: 1\n\nenvs/a\nmissing\n```\n",
        "envs/a": "# A\n```{include} ../../README.md\n```\n```{include} nowhere.md\n```\n",
        "orphan": "# not in any toctree\n",
    }
    assert toctree_problems(site) == ["index.md: the toctree names missing, which is no page",
                                      "orphan.md is in no toctree reached from index.md"]
    docs = tmp_path / "docs"
    (docs / "envs").mkdir(parents=True)
    (tmp_path / "README.md").write_text("x")
    assert missing_includes(site, docs=docs) == ["envs/a.md includes nowhere.md, which is not a file"]
    (docs / "envs" / "nowhere.md").write_text("x")
    assert missing_includes(site, docs=docs) == []

    text = ("```bash\n# python -m not.a.command\nOMP_NUM_THREADS=1 python -m benchmarks.mfec_speed --steps 9 \\\n"
            "  --env X && python -m benchmarks.nonesuch\npython3 -m venv .venv  # python -m in.comment\n```\n"
            "```python\npython -m in.python.block\n```\n")
    assert bash_modules(text) == ["benchmarks.mfec_speed", "benchmarks.nonesuch", "venv"]
    assert module_problem("benchmarks.mfec_speed") is None  # a module with a main block
    assert module_problem("benchmarks.paper") is None  # a package with __main__
    assert module_problem("venv") is None
    assert module_problem("benchmarks.nonesuch") == "benchmarks.nonesuch: no module benchmarks.nonesuch"
    assert module_problem("nonesuch_top.x") == "nonesuch_top.x: no module nonesuch_top"
    assert "no `if __name__" in module_problem("benchmarks.mfec")  # python -m would run, and do nothing
    assert module_problem("benchmarks.sweep") == "benchmarks.sweep: a package without __main__"

    def f(self, a, b=0.5, *, c="g"):
        pass

    table = ("## Arguments\n\n| Argument | Default | Meaning |\n|---|---|---|\n| `a` | required | x |\n"
             "| `b` | `0.50` | y |\n| `c` | `\"g\"` | z |\n\n## Next\n\n| `z` | 1 | not this table |\n")
    rows = argument_rows(table)
    assert rows == [("a", "required"), ("b", "0.50"), ("c", '"g"')]
    assert argument_problems(rows, f) == []
    assert argument_problems(rows + [("d", "0")], f) == ["d: in the table, not a parameter"]
    assert argument_problems(rows[1:], f) == ["a: a parameter the table lacks"]
    assert argument_problems(rows + [("c", '"g"')], f) == ["c: listed 2 times"]
    assert argument_problems([rows[0], ("b", "0.6"), ("c", "g")], f) == [
        "b: default 0.6 in the table, 0.5 in the code", "c: default 'g' in the table is not a Python literal"]
    assert argument_problems([("a", "1"), rows[1], rows[2]], f) == ["a: required in the code, default 1 in the table"]


def test_the_preset_tables_v4_column_is_v4s_preset():
    """The RobotinoBox page's preset table gives, in its v4 column, each constant of every floor's v4
    preset as ``robotino_env.drive.DRIVES_V4`` holds it (4 significant digits), brown's first."""
    from robotino_env.drive import DRIVES_V4

    text = (DOCS / "envs" / "robotinobox.md").read_text()
    table = text[text.index("The presets (`DRIVE_V0`"):text.index("Measured on a free floor")]
    rows = {ln.split("|")[1].strip(): ln.split("|")[6].strip() for ln in table.splitlines() if ln.startswith("| ")}
    assert rows[""].startswith("v4 (brown")
    g = lambda x: f"{x:.4g}"  # noqa: E731
    brown = DRIVES_V4["brown"]
    assert rows["servo gain kv"] == f"{g(brown.servo_gain)} N m s/rad"
    assert rows["torque limit"] == f"{g(brown.torque_limit)} N m"
    assert rows["dead time, ramp"] == f"{brown.dead_time * 1000:g} ms, 0 (a step)" and brown.ramp_time == 0.0
    assert rows["integrator"] == "as v2" and brown.integrator == "euler" and brown.setpoint_at == "start"
    assert rows["torque constant k_t"] == f"{g(brown.torque_constant)} N m/A"
    assert rows["no-load current I0, c"] == f"{g(brown.current_offset)} A, {g(brown.current_per_speed)} A s/rad"
    for name, field, unit in (("wheel friction", "wheel_friction", "N m"), ("axle friction", "axle_friction", "N m"),
                              ("speed shortfall", "speed_shortfall", "rad/s at the wheel"),
                              ("rolling radius", "rolling_radius", "m")):
        others = ", ".join(f"{s} {g(getattr(DRIVES_V4[s], field))}" for s in ("gray", "green", "table"))
        assert rows[name] == f"{g(getattr(brown, field))} {unit} ({others})", name
    ms = lambda s: f"{DRIVES_V4[s].timestep * 1000:g} ms"  # noqa: E731
    assert rows["timestep"] == f"{ms('brown')} (gray {ms('gray')}, green {ms('green')}; table {ms('table')})"
    cf = {s: DRIVES_V4[s].contact_friction or 1.0 for s in DRIVES_V4}  # 0: the XML's 1.0
    assert cf["gray"] == cf["green"]
    assert rows["wheel-floor friction"] == f"{cf['brown']:.1f} (gray, green {cf['gray']:.1f}; table {cf['table']:.1f})"
