"""Where the bundled data live (``data/``, ``timetables/``) and how a user-given name is found.

Everything that names a default file goes through the constants here (``DEFAULT_LINE`` ...), so
that the Babylon defaults are spelled out once.
"""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = PROJECT_ROOT / "data"
TIMETABLE_DIR = PROJECT_ROOT / "timetables"

# the reference case's defaults, as names resolved by resolve_data_file
DEFAULT_LINE = "babylon"
DEFAULT_VEHICLE = "m7_10car"
DEFAULT_NETWORK = "babylon"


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


def bundled_file(kind: str, name: str) -> Path:
    """A bundled data file by kind and name (``bundled_file("published", "x.csv")``)."""
    return DATA_DIR / kind / name


def bundled_dir(kind: str) -> Path:
    """A folder of bundled data (``bundled_dir("plans")``)."""
    return DATA_DIR / kind
