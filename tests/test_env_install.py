"""The MJCF assets travel inside the wheel: a non-editable install finds them."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_contains_assets_and_env_runs_from_it(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
    )
    (wheel,) = tmp_path.glob("robotino_esmc-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "robotino_env/assets/robotino/scene.xml" in names
    assert "robotino_env/assets/robotino/robotino.xml" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import robotino_env, robotino_env.assets_path as a; "
        "p = a.asset_path('robotino', 'scene.xml'); "
        f"assert str(p).startswith({str(site)!r}), p; "
        "env = robotino_env.RobotinoBoxEnv(); env.reset(seed=0); env.step(0); print('ok')"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
