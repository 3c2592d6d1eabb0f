"""Fixtures of the what-if tests (the cases themselves: whatif_cases.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from whatif_cases import small_timetable_csv


@pytest.fixture(scope="session")
def small_tt(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("whatif_tt") / "small.csv"
    p.write_text(small_timetable_csv(), encoding="utf-8")
    return p
