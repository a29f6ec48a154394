"""Where the shipped data (``static/``) lives, in a source checkout and in an installed wheel alike."""

from __future__ import annotations

from pathlib import Path

# ``static`` is installed next to ``core`` (site-packages/static, or the checkout's static/).
STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def static_path(*parts: str) -> Path:
    return STATIC_DIR.joinpath(*parts)
