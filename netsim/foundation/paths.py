"""Where the bundled data live and how a user-given name is found; the user cache directory.

The bundled data (``data/<kind>/...`` and ``timetables/*.csv`` at the top of the repository) ship
in the wheel as the data folders ``netsim/_data/`` and ``netsim/_timetables/`` (pyproject maps
them); they are found with :mod:`importlib.resources` relative to the imported ``netsim``
package, so an installed netsim reads its own copy from any working directory. A source checkout
(editable install, or ``pythonpath = "."`` in the tests) has no ``netsim/_data/``: there the
checkout's own ``data/`` and ``timetables/`` next to the ``netsim/`` folder are used.

Everything that names a default file goes through the constants here (``DEFAULT_LINE`` ...), so
that the Babylon defaults are spelled out once.
"""

from __future__ import annotations

import os
from functools import lru_cache
from importlib import resources
from pathlib import Path

# the reference case's defaults, as names resolved by resolve_data_file
DEFAULT_LINE = "babylon"
DEFAULT_VEHICLE = "m7_10car"
DEFAULT_NETWORK = "babylon"

# the folder inside the installed package, and the folder at the top of a source checkout
_BUNDLES = {"data": ("_data", "data"), "timetables": ("_timetables", "timetables")}
# suffixes tried after a bare name (``babylon`` -> ``babylon.yaml``; ``allen2022_table5_8`` -> .csv)
_SUFFIXES = (".yaml", ".csv")


@lru_cache(maxsize=None)
def _bundle_root(bundle: str) -> Path:
    installed, checkout = _BUNDLES[bundle]
    pkg = resources.files("netsim")
    for cand in (pkg / installed, pkg / ".." / checkout):
        if cand.is_dir():
            # a wheel installs unzipped, so the folder is a real directory the loaders can open
            return Path(str(cand)).resolve()
    raise FileNotFoundError(f"netsim's bundled {bundle} folder is missing (looked for "
                            f"{pkg / installed} and {pkg / '..' / checkout})")


def _find(p: Path, folder: Path) -> Path | None:
    for cand in (folder / p, *(folder / (p.name + s) for s in _SUFFIXES)):
        if cand.is_file():
            return cand
    return None


def resolve_data_file(name: str | Path, kind: str) -> Path:
    """Resolve a user-given file name.

    A path that exists (relative to the working directory) wins; otherwise a bare
    name such as ``babylon`` or ``m7_10car.yaml`` is looked up in the bundled ``data/<kind>/``
    (``.yaml`` then ``.csv`` appended if the name has no such file).
    """
    p = Path(name)
    if p.exists():
        return p
    return _find(p, bundled_dir(kind)) or p  # the loader reports the missing file with its name


def resolve_timetable(name: str | Path) -> Path:
    """Resolve a user-given timetable: an existing path wins, else a bundled timetable by name
    (``babylon_2022`` or ``babylon_2022.csv``)."""
    p = Path(name)
    if p.exists():
        return p
    return _find(p, bundled_timetable_dir()) or p


def bundled_file(kind: str, name: str) -> Path:
    """A bundled data file by kind and name (``bundled_file("published", "x.csv")``)."""
    return bundled_dir(kind) / name


def bundled_dir(kind: str) -> Path:
    """A folder of bundled data (``bundled_dir("plans")``)."""
    return _bundle_root("data") / kind


def bundled_timetable_dir() -> Path:
    """The folder of the bundled timetables (``babylon_2022.csv``, ``two_train_sync.csv`` ...)."""
    return _bundle_root("timetables")


def user_cache_dir(*parts: str) -> Path:
    """netsim's per-user cache folder (``user_cache_dir("plans")``), not created here.

    Follows the XDG base-directory convention: ``$XDG_CACHE_HOME/netsim`` when that is set to an
    absolute path, else ``~/.cache/netsim``.
    """
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache"
    return root.joinpath("netsim", *parts)
