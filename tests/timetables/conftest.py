"""Fixtures of the timetable tests."""

import pytest

from gtfs_fixture import write_feed


@pytest.fixture
def gtfs_feed():
    """write_feed(root, files=None, *, as_zip=False, folder="") -> path of a small GTFS feed."""
    return write_feed
