"""timetables/babylon_2022.csv: service pattern, annual counts per tariff period, reproducibility."""

import datetime as dt
import subprocess
import sys

import pytest

from netsim.foundation.calendar import day_type_counts
from netsim.driving import flat_out_run
from netsim.line import load_line
from netsim.timetable import annual_trips_by_period, load_timetable, trips_per_hour
from netsim.vehicle import load_vehicle, train_params
from optimise.tariffs import load_tariff

TT = "timetables/babylon_2022.csv"
# Allen (2022) Sec. 5.3.1 / Table 5.5 (data/published/allen2022_table5_5_trains.csv)
PUBLISHED = {"summer_peak": 4299, "winter_peak": 8597, "off_peak": 10286}
AM_PEAK_WB = range(6, 10)      # westbound arrivals at Jamaica
PM_PEAK_EB = range(16, 20)     # eastbound departures from Jamaica
DAY_HOURS = range(6, 22)       # hours with "off-peak" service of 2-3 trains per direction


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


@pytest.fixture(scope="module")
def tt(line):
    return load_timetable(TT, line)


def _dir(trips, d):
    return [t for t in trips if t.direction == d]


def test_published_counts_file_matches():
    import csv
    with open("data/published/allen2022_table5_5_trains.csv") as fh:
        rows = {r["tariff_period"]: int(r["trains_per_year"])
                for r in csv.DictReader(l for l in fh if not l.startswith("#"))}
    assert rows == PUBLISHED


def test_generator_reproduces_the_committed_file():
    r = subprocess.run([sys.executable, "timetables/generate_babylon_2022.py", "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reproduced exactly" in r.stdout


def test_trains_per_day(tt):
    wd = tt.by_service("weekday")
    assert len(wd) == 125                          # MTA: 125 trains per weekday before Feb 2023
    assert (len(_dir(wd, "eastbound")), len(_dir(wd, "westbound"))) == (64, 61)
    for day in ("saturday", "sunday"):
        ts = tt.by_service(day)
        assert (len(_dir(ts, "eastbound")), len(_dir(ts, "westbound"))) == (61, 61)


def test_peak_direction_5_to_8_per_hour_and_2_to_3_off_peak(tt):
    wd = tt.by_service("weekday")
    eb = trips_per_hour(_dir(wd, "eastbound"), "JAM", at="departure")
    wb = trips_per_hour(_dir(wd, "westbound"), "JAM", at="arrival")
    for h in PM_PEAK_EB:
        assert 5 <= eb[h] <= 8, (h, eb[h])
    for h in AM_PEAK_WB:
        assert 5 <= wb[h] <= 8, (h, wb[h])
    for h in DAY_HOURS:
        if h not in PM_PEAK_EB:
            assert 2 <= eb[h] <= 3, (h, eb[h])
        if h not in AM_PEAK_WB:
            assert 2 <= wb[h] <= 3, (h, wb[h])
    assert max(eb.values()) <= 8 and max(wb.values()) <= 8
    for day in ("saturday", "sunday"):
        ts = tt.by_service(day)
        for d, at in (("eastbound", "departure"), ("westbound", "arrival")):
            c = trips_per_hour(_dir(ts, d), "JAM", at=at)
            assert all(2 <= c[h] <= 3 for h in DAY_HOURS), (day, d, c)


def test_annual_eastbound_trains_per_tariff_period_within_5_percent(tt):
    assert day_type_counts(2022) == {"weekday": 256, "saturday": 52, "sunday": 57}
    counts = annual_trips_by_period(tt, load_tariff("coned_tou_allen2022"))
    for period, published in PUBLISHED.items():
        assert abs(counts[period] - published) / published < 0.05, (period, counts[period], published)
    # the closed form: 50 eastbound weekday departures in 08:00-22:00 x 86 summer / 170 winter weekdays
    assert (counts["summer_peak"], counts["winter_peak"]) == (50 * 86, 50 * 170)
    assert counts["off_peak"] == 14 * 256 + 61 * (52 + 57)


def test_period_counting_agrees_with_period_of(tt):
    """The vectorised count uses the same rule as Tariff.period_of at the first departure."""
    tariff = load_tariff("coned_tou_allen2022")
    day = dt.date(2022, 7, 12)                      # a summer Tuesday
    eb = _dir(tt.by_service("weekday"), "eastbound")
    by_period = {}
    for t in eb:
        when = dt.datetime.combine(day, dt.time()) + dt.timedelta(seconds=t.first_departure_s)
        p = tariff.period_of(when)
        by_period[p] = by_period.get(p, 0) + 1
    assert by_period == {"summer_peak": 50, "off_peak": 14}


def test_stopping_patterns(tt, line):
    trips = tt.trips
    east = set(line.codes[line.codes.index("LYN"):])
    for t in trips:
        calls = [s.station for s in t.stops]
        assert east <= set(calls)                   # all stops Lynbrook - Seaford
    nonstop = [t for t in trips if not {"SAB", "VSM"} & {s.station for s in t.stops}]
    sab = [t for t in trips if "SAB" in {s.station for s in t.stops}]
    vsm = [t for t in trips if "VSM" in {s.station for s in t.stops}]
    assert len(nonstop) / len(trips) > 0.7          # most run Jamaica - Lynbrook non-stop
    assert 0 < len(sab) < 0.25 * len(trips) and 0 < len(vsm) < 0.2 * len(trips)


def test_loads_and_vehicle(tt):
    for t in tt.trips:
        assert t.vehicle == "m7_10car"
        h = t.first_departure_s / 3600
        peak = t.service_id == "weekday" and (6 <= h < 10 or 16 <= h < 22)
        assert t.load == ("peak" if peak else "offpeak"), t.trip_id
    assert any(t.load == "peak" for t in tt.trips)


def test_running_times_are_tps_flat_out_plus_allowance(tt, line):
    """Every scheduled leg >= 1.08 x the TPS flat-out time, < that + 30 s, in 30 s steps."""
    veh = load_vehicle("data/vehicles/m7_10car.yaml")
    tps = {ld: train_params(veh, ld) for ld in ("peak", "offpeak")}
    cache = {}
    for t in tt.trips:
        for lg in t.legs():
            key = (lg.origin, lg.destination, t.load)
            if key not in cache:
                cache[key] = flat_out_run(tps[t.load], line.path(lg.origin, lg.destination)).running_time_s
            need = 1.08 * cache[key]
            assert need <= lg.running_time_s < need + 30, (t.trip_id, key, lg.running_time_s, need)
            assert lg.running_time_s % 30 == 0
    assert cache[("JAM", "LYN", "peak")] == pytest.approx(468, abs=5)    # cf. LIRR's 13-14 min
    for s in (st for t in tt.trips for st in t.stops[1:-1]):
        assert s.dwell_s == 30
    assert all(t.stops[0].dwell_s == 120 for t in tt.trips if t.origin == "JAM")


def test_no_overtaking_and_3_minute_headways(tt):
    for day in tt.service_ids:
        for d in ("eastbound", "westbound"):
            ts = _dir(tt.by_service(day), d)
            for a, b in zip(ts, ts[1:]):
                ta = {s.station: s.time_in_s for s in a.stops}
                gaps = [s.time_in_s - ta[s.station] for s in b.stops if s.station in ta]
                assert min(gaps) >= 180, (a.trip_id, b.trip_id, gaps)
