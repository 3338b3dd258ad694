"""Where the shipped assets live (URDF, maps, policies).

ssw is used from a source checkout (``pip install -e .``); assets sit in ``<repo>/assets``.
``SSW_ASSETS`` overrides the folder.
"""

from __future__ import annotations

import os
from pathlib import Path


def assets_dir() -> Path:
    env = os.environ.get("SSW_ASSETS")
    return Path(env) if env else Path(__file__).resolve().parents[1] / "assets"


def asset_path(*parts: str) -> Path:
    return assets_dir().joinpath(*parts)
