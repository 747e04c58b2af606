"""Rebuild this folder's subset of BrOleg5/research-wheel-slippage from the original files.

    python assets/data/wheel-slippage/rebuild.py /path/to/research-wheel-slippage [--commit SHA]

The argument is a clone of https://github.com/BrOleg5/research-wheel-slippage (Apache-2.0; the
subset was made from commit b4303b4c142a785a2a26468727d7156f8d39a9ec). The script selects, it
does not convert: every value is the original file's text, in its original unit.

- ``runs_<surface>.csv.gz`` (gray, green, brown, table): the runs of
  ``datasets/for_research_movement_direction/one_surface_type/<surface>_surface/expNN.csv`` whose
  set direction is a multiple of 15 deg (24 of the 72 directions, every speed recorded there), with
  the columns ``KEEP`` and two added in front: ``exp`` (the file's number) and, once per file, its
  rows in order. Set speed and direction are the file's own ``xsetspeed``/``ysetspeed``.
- ``spin_<name>.csv.gz``: ``datasets/dc_motor_model_identification/<name>.csv`` for
  ``data_for_identification_with_integral`` and ``validation_data`` whole (all three motors at one
  set speed: the robot turns on the spot; steps from rest, to rest and reversals).

Units (the files' second header line): t ms; set speeds m/s; motor set speeds and velocities rad/s
at the motor shaft; positions encoder ticks; currents A (unsigned); xpos/ypos camera pixels
(``config/camera_params.json``: 1.8405 / 1.8372 mm per pixel); ang deg.
"""

from __future__ import annotations

import argparse
import gzip
import math
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE_COMMIT = "b4303b4c142a785a2a26468727d7156f8d39a9ec"
SURFACES = ("gray", "green", "brown", "table")
RUN_DIR = "datasets/for_research_movement_direction/one_surface_type/{surface}_surface"
SPIN_DIR = "datasets/dc_motor_model_identification"
SPIN_FILES = ("data_for_identification_with_integral", "validation_data")
KEEP = (
    "t", "xsetspeed", "ysetspeed", "m1setvel", "m2setvel", "m3setvel", "m1pos", "m2pos", "m3pos",
    "m1vel", "m2vel", "m3vel", "m1cur", "m2cur", "m3cur", "xpos", "ypos", "ang",
)
DIRECTION_STEP_DEG = 15


def _read(repo: Path, commit: str | None, path: str) -> str:
    if commit is None:
        return (repo / path).read_text()
    return subprocess.run(["git", "-C", str(repo), "show", f"{commit}:{path}"], check=True,
                          capture_output=True, text=True).stdout


def _list(repo: Path, commit: str | None, folder: str) -> list[str]:
    if commit is None:
        return sorted(p.name for p in (repo / folder).glob("exp*.csv"))
    out = subprocess.run(["git", "-C", str(repo), "ls-tree", "--name-only", f"{commit}:{folder}"],
                         check=True, capture_output=True, text=True).stdout
    return sorted(n for n in out.split() if n.startswith("exp") and n.endswith(".csv"))


def _rows(text: str) -> tuple[list[str], list[list[str]]]:
    """The file's variable names (third header line) and data rows, trailing ';' dropped."""
    lines = [ln.rstrip("\r").rstrip(";") for ln in text.splitlines() if ln.strip()]
    names = lines[2].split(";")
    return names, [ln.split(";") for ln in lines[3:]]


def direction_deg(xset: float, yset: float) -> int:
    return int(round(math.degrees(math.atan2(yset, xset)))) % 360


def rebuild(repo: Path, commit: str | None = None, out: Path = HERE) -> list[Path]:
    written = []
    for surface in SURFACES:
        folder = RUN_DIR.format(surface=surface)
        lines = [";".join(("exp",) + KEEP)]
        for name in _list(repo, commit, folder):
            names, rows = _rows(_read(repo, commit, f"{folder}/{name}"))
            idx = [names.index(k) for k in KEEP]
            first = rows[0]
            d = direction_deg(float(first[names.index("xsetspeed")]), float(first[names.index("ysetspeed")]))
            if d % DIRECTION_STEP_DEG:
                continue
            exp = name[3:-4]
            lines += [";".join([exp] + [r[i] for i in idx]) for r in rows]
        path = out / f"runs_{surface}.csv.gz"
        with gzip.GzipFile(path, "wb", mtime=0) as f:  # mtime 0: the same bytes on every rebuild
            f.write(("\n".join(lines) + "\n").encode())
        written.append(path)
    for name in SPIN_FILES:
        names, rows = _rows(_read(repo, commit, f"{SPIN_DIR}/{name}.csv"))
        path = out / f"spin_{name}.csv.gz"
        with gzip.GzipFile(path, "wb", mtime=0) as f:
            f.write(("\n".join([";".join(names)] + [";".join(r) for r in rows]) + "\n").encode())
        written.append(path)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("repo", type=Path, help="a clone (or bare git dir) of BrOleg5/research-wheel-slippage")
    parser.add_argument("--commit", default=None,
                        help=f"read this commit with git show instead of the work tree (the subset's: {SOURCE_COMMIT})")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args()
    for path in rebuild(args.repo, args.commit, args.out):
        print(path, path.stat().st_size, "bytes")


if __name__ == "__main__":
    main()
