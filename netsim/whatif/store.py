"""Scenarios and the result store that lets an interrupted sweep resume.

A :class:`Scenario` is everything one task needs, as plain JSON-able data: what to run
(``task``), its inputs (the derived timetable's text itself, file names with the SHA-256 of
their contents, numbers) and the swept parameters shown in ``scenarios.csv``. Its key is the
SHA-256 of those inputs and the netsim version, so a changed timetable, tariff file or option
gives a new key and a stale result is never reused.

:class:`ResultStore` keeps one JSON file per finished scenario, ``<key>.json`` (written
atomically, after the scenario's run directory is complete); a sweep that is started again
skips every scenario whose key is there.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from netsim import __version__
from netsim.foundation.io import write_json


def file_digest(path: str | Path | None) -> str | None:
    """SHA-256 of a file's bytes (None for no file; InputError naming it if unreadable)."""
    if path is None:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as e:
        from netsim.foundation.errors import InputError
        raise InputError(f"cannot read the file ({e.strerror})", file=path) from None


@dataclass(frozen=True)
class Scenario:
    """One scenario of a sweep.

    ``name``: its run directory and row label; ``params``: the swept values (the first columns
    of ``scenarios.csv``); ``task``: ``run`` | ``paper`` | ``network``; ``inputs``: the task's
    arguments; ``digests``: SHA-256 of every input file's contents; ``baseline``: the inputs
    of a shared simulation this scenario reuses (network mode, economics only), or None.
    """

    name: str
    params: dict[str, Any]
    task: str
    inputs: dict[str, Any]
    digests: dict[str, str | None] = field(default_factory=dict)
    baseline: dict[str, Any] | None = None

    @property
    def key(self) -> str:
        blob = json.dumps({"version": __version__, "task": self.task, "inputs": self.inputs,
                           "digests": self.digests, "baseline": self.baseline},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:24]


class ResultStore:
    """Finished scenarios' rows by key, one JSON file each, in ``folder``."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        p = self.path(key)
        if not p.exists():
            return None
        try:
            return json.loads(p.read_text(encoding="utf-8"))["row"]
        except (ValueError, KeyError):       # unreadable: computed again
            return None

    def put(self, scenario: Scenario, row: dict[str, Any], wall_s: float | None = None) -> None:
        write_json(self.path(scenario.key), {"name": scenario.name, "params": scenario.params,
                                             "task": scenario.task, "wall_s": wall_s, "row": row})

    def keys(self) -> set[str]:
        return {p.stem for p in self.folder.glob("*.json")}
