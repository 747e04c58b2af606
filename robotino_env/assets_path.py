"""Where the MJCF model lies: inside the installed package, or in the source tree."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def asset_path(*parts: str) -> Path:
    """Absolute path of a file under ``assets/``.

    A wheel installs the top-level ``assets/`` folder as ``robotino_env/assets`` (see
    ``pyproject.toml``); a source checkout or an editable install finds it beside the package.
    """
    for root in (_PACKAGE_DIR / "assets", _PACKAGE_DIR.parent / "assets"):
        path = root.joinpath(*parts)
        if path.exists():
            return path
    raise FileNotFoundError(
        f"asset {'/'.join(parts)} not found in {_PACKAGE_DIR / 'assets'} or {_PACKAGE_DIR.parent / 'assets'}"
    )
