"""The service calendar: which day type (weekday, Saturday, Sunday) runs on each date.

The major holidays run Sunday service (LIRR practice; issue #4): New Year's Day, Memorial
Day, Independence Day, Labor Day, Thanksgiving and Christmas.
"""

from __future__ import annotations

import datetime as dt
from collections import Counter

DAY_TYPES = ("weekday", "saturday", "sunday")


def _nth_weekday(year: int, month: int, weekday: int, n: int) -> dt.date:
    """n-th (1-based; -1 = last) given weekday (Mon=0) of a month."""
    if n > 0:
        d = dt.date(year, month, 1)
        d += dt.timedelta(days=(weekday - d.weekday()) % 7)
        return d + dt.timedelta(weeks=n - 1)
    nxt = dt.date(year + (month == 12), month % 12 + 1, 1)
    d = nxt - dt.timedelta(days=1)
    return d - dt.timedelta(days=(d.weekday() - weekday) % 7)


def major_holidays(year: int) -> dict[dt.date, str]:
    """The holidays that run Sunday service, on their actual dates (not observed days)."""
    return {
        dt.date(year, 1, 1): "New Year's Day",
        _nth_weekday(year, 5, 0, -1): "Memorial Day",
        dt.date(year, 7, 4): "Independence Day",
        _nth_weekday(year, 9, 0, 1): "Labor Day",
        _nth_weekday(year, 11, 3, 4): "Thanksgiving",
        dt.date(year, 12, 25): "Christmas Day",
    }


def service_day_type(day: dt.date) -> str:
    """``weekday``, ``saturday`` or ``sunday`` (holidays run Sunday service)."""
    if day in major_holidays(day.year):
        return "sunday"
    wd = day.weekday()
    return "weekday" if wd < 5 else ("saturday" if wd == 5 else "sunday")


def dates_of_year(year: int = 2022) -> list[dt.date]:
    d, out = dt.date(year, 1, 1), []
    while d.year == year:
        out.append(d)
        d += dt.timedelta(days=1)
    return out


def day_type_counts(year: int = 2022) -> dict[str, int]:
    """How many days of each service type the year has (2022: 256 / 52 / 57)."""
    c = Counter(service_day_type(d) for d in dates_of_year(year))
    return {k: c.get(k, 0) for k in DAY_TYPES}
