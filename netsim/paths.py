"""Where the project's bundled data live (``data/``, ``timetables/``)."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = PROJECT_ROOT / "data"
TIMETABLE_DIR = PROJECT_ROOT / "timetables"


def resolve_data_file(name: str | Path, kind: str) -> Path:
    """Resolve a user-given file name.

    A path that exists (relative to the working directory) wins; otherwise a bare
    name such as ``babylon`` or ``m7_10car.yaml`` is looked up in ``data/<kind>/``.
    """
    p = Path(name)
    if p.exists():
        return p
    for cand in (DATA_DIR / kind / p, DATA_DIR / kind / (p.name + ".yaml")):
        if cand.exists():
            return cand
    return p  # the loader reports the missing file with its name
