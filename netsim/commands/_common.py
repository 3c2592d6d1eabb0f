"""Helpers shared by the sub-commands."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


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


def prepare_out_dir(path: str | Path) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        from netsim.errors import InputError
        raise InputError("exists and is not a directory", where="--out", file=p)
    p.mkdir(parents=True, exist_ok=True)
    return p


def write_csv(path: Path, frame) -> None:
    """Write a pandas DataFrame as CSV atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".csv")
    os.close(fd)
    frame.to_csv(tmp, index=False)
    os.replace(tmp, path)


def load_train(vehicle: str, load: str):
    """(VehicleFile, TrainParams) from a vehicle file name or path."""
    from netsim.paths import resolve_data_file
    from netsim.vehicle import load_vehicle, train_params
    vpath = resolve_data_file(vehicle, "vehicles")
    veh = load_vehicle(vpath)
    return veh, train_params(veh, load, file=vpath)


def load_line_arg(line: str):
    from netsim.line import load_line
    from netsim.paths import resolve_data_file
    return load_line(resolve_data_file(line, "lines"))
