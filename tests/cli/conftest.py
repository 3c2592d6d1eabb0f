"""Hostile files for the CLI tests, each a small edit of a bundled file written to tmp_path."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]



def _yaml(name: str) -> dict:
    return yaml.safe_load((ROOT / "data" / name).read_text(encoding="utf-8"))


class Hostile:
    """Writes edited copies of bundled files: ``h.network(tracks=1)`` -> a path."""

    def __init__(self, folder: Path) -> None:
        self.dir = folder

    def _write(self, name: str, data) -> str:
        p = self.dir / name
        p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False),
                     encoding="utf-8")
        return str(p)

    def network(self, name="net.yaml", edit=None, **top) -> str:
        d = _yaml("networks/babylon.yaml")
        d.update(top)
        if edit:
            edit(d)
        return self._write(name, d)

    def wess(self, name="wess.yaml", **fields) -> str:
        d = _yaml("networks/babylon_wess_example.yaml")
        d["wess"] = d["wess"][:1]
        d["wess"][0].update(fields)
        return self._write(name, d)

    def line(self, name="line.yaml", edit=None) -> str:
        d = _yaml("lines/babylon.yaml")
        if edit:
            edit(d)
        return self._write(name, d)

    def tariff(self, name="tariff.yaml", edit=None) -> str:
        d = _yaml("tariffs/coned_tou_allen2022.yaml")
        if edit:
            edit(d)
        return self._write(name, d)

    def timetable(self, name="tt.csv", vehicle="m7_10car", load="peak") -> str:
        text = (ROOT / "timetables" / "two_train_sync.csv").read_text(encoding="utf-8")
        text = text.replace(",m7_10car,peak", f",{vehicle},{load}")
        return self._write(name, text)

    def file(self, name="a_file") -> str:
        return self._write(name, "not a folder\n")


@pytest.fixture
def hostile(tmp_path) -> Hostile:
    d = tmp_path / "inputs"
    d.mkdir()
    return Hostile(d)
