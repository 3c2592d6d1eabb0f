"""Loading YAML data files through pydantic schemas that forbid unknown keys.

Every validation problem becomes one :class:`~netsim.foundation.errors.InputError` naming the
file and the field path (``stations[3].chainage_m``) and what was expected.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from netsim.foundation.errors import InputError

M = TypeVar("M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every schema: unknown keys are errors, models are immutable, and every float
    field of every schema must be a finite number (``.nan``, ``.inf`` and ``-.inf`` in a YAML
    file are errors that name the field). A field that may be infinite says so by its type,
    :data:`MaybeInfinite`."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


#: The explicit opt-out of :class:`Strict`'s finite-number rule, for a field where an infinite
#: value means something (e.g. "no limit"); NaN is still accepted by pydantic here, so a
#: validator of the field should reject it if it matters.
MaybeInfinite = Annotated[float, Field(allow_inf_nan=True)]


#: the simulation tick every command accepts [s]: below 1 ms the runs take hours for nothing, above
#: 10 s a train covers a station spacing's worth of braking in a few ticks (the running times of
#: the bundled line drift by ~1 % at 10 s) and the kernel's results stop meaning anything
TICK_RANGE_S = (1e-3, 10.0)


def check_tick_s(dt_s: float, option: str = "--dt-s") -> float:
    """``dt_s`` [s] if it is a finite tick within :data:`TICK_RANGE_S`; else an InputError."""
    lo, hi = TICK_RANGE_S
    if not (isinstance(dt_s, (int, float)) and lo <= dt_s <= hi):
        raise InputError(f"expected a tick between {lo:g} and {hi:g} s, got {dt_s!r}", where=option)
    return float(dt_s)


def _field_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def format_validation_error(err: ValidationError, file: str | Path) -> InputError:
    first = err.errors()[0]
    loc = tuple(p for p in first["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    # pydantic adds the union/tag member name to loc for tagged unions; keep it, it helps
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown key (not in the schema)"
    elif first["type"] == "missing":
        msg = "required field is missing"
    elif first["type"] == "finite_number":
        msg = f"expected a finite number, got {first.get('input')!r}"
    more = len(err.errors()) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''})"
    return InputError(msg, file=file, where=_field_path(loc))


def read_text(path: str | Path, what: str = "text") -> str:
    """A file's UTF-8 text (a byte-order mark is dropped). A missing file, a directory or
    bytes that are not UTF-8 become one InputError naming the file (and the line)."""
    path = Path(path)
    if not path.exists():
        raise InputError("file not found", file=path)
    if path.is_dir():
        raise InputError(f"is a directory, expected a {what} file", file=path)
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte {e.start} is 0x{data[e.start]:02x}); "
                         "save the file as UTF-8", file=path, where=f"line {line}") from None


def read_yaml(path: str | Path) -> Any:
    path = Path(path)
    text = read_text(path, "YAML")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise InputError(f"not valid YAML ({getattr(e, 'problem', e)})", file=path,
                         where=where) from None
    if not isinstance(data, dict):
        raise InputError("expected a mapping of keys at the top level", file=path)
    return data


def load_model(path: str | Path, model: type[M], data: Any | None = None) -> M:
    """Read ``path`` (or validate ``data`` given for it) into ``model``."""
    if data is None:
        data = read_yaml(path)
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise format_validation_error(e, path) from None
