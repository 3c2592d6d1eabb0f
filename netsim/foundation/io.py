"""Atomic file writing: every result file is written to a temporary name beside it and renamed,
so no half-written file is ever presented under its final name."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from netsim.foundation.errors import InputError


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _clean(obj.item())
    return obj


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (a temp file renamed), so no half-written summary is left."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(_clean(data), fh, indent=2, sort_keys=False)
        fh.write("\n")
    os.replace(tmp, path)


def write_csv(path: Path, frame) -> None:
    """Write a pandas DataFrame as CSV atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".csv")
    os.close(fd)
    frame.to_csv(tmp, index=False)
    os.replace(tmp, path)


def save_figure(fig, path: Path) -> None:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(".tmp-" + path.name)
    fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    tmp.replace(path)


def prepare_out_dir(path: str | Path) -> Path:
    """The output folder, created if needed; an existing non-folder is bad input."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError("exists and is not a directory", where="--out", file=p)
    p.mkdir(parents=True, exist_ok=True)
    return p
