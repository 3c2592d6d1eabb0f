"""``netsim timetable from-gtfs`` on the project's own small GTFS fixture (conftest.py)."""

import pytest

from gtfs_fixture import FEED
from netsim.cli import run
from netsim.gtfs import convert_route
from netsim.line import load_line
from netsim.timetable import load_timetable, parse_time


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


def convert_cli(feed, out, route="BAB"):
    return run(["timetable", "from-gtfs", str(feed), "--route", route, "--line", "babylon",
                "--out", str(out)])


@pytest.mark.parametrize("as_zip, folder", [(False, ""), (True, ""), (True, "gtfs/")])
def test_convert_directory_and_zip(tmp_path, gtfs_feed, line, capsys, as_zip, folder):
    feed = gtfs_feed(tmp_path, as_zip=as_zip, folder=folder)
    out = tmp_path / "bab.csv"
    assert convert_cli(feed, out) == 0
    msg = capsys.readouterr().out
    assert "4 trips of route 1" in msg and "skipped 1 trip: calls at fewer than 2" in msg
    # T5's service runs on one Saturday only (a special): not the representative Saturday
    assert "skipped 1 trip: its service does not run on the chosen dates" in msg
    # the chosen dates are reported: the first non-holiday date of each type's usual services
    assert "weekday: 2022-01-03 (Monday), services WK [representative" in msg
    assert "saturday: 2022-01-08 (Saturday), services WE" in msg     # 01-01 is New Year's Day
    assert "sunday: 2022-01-02 (Sunday), services WE" in msg
    tt = load_timetable(out, line)
    assert [t.trip_id for t in tt.trips] == ["T1", "T2", "T3_saturday", "T3_sunday"]

    t1 = tt.trip("T1")      # Penn Station and stop 99 dropped; Lynbrook matched by name
    assert (t1.service_id, t1.direction) == ("weekday", "eastbound")
    assert [(s.station, s.arrival_s, s.departure_s) for s in t1.stops] == [
        ("JAM", parse_time("07:58:00"), parse_time("08:00:00")),
        ("LYN", parse_time("08:09:00"), parse_time("08:09:30")),
        ("RVC", parse_time("08:12:00"), parse_time("08:12:30")),
        ("BWN", parse_time("08:15:00"), None)]            # leaves the line: no departure
    t2 = tt.trip("T2")      # the platform stop 6 takes its parent's station (RVC)
    assert t2.direction == "westbound"
    assert [s.station for s in t2.stops] == ["BWN", "RVC", "LYN", "JAM"]
    assert [s.stop_sequence for s in t2.stops] == [1, 2, 3, 4]
    # a Saturday+Sunday service: once per day type; GTFS sequences 10, 20 renumbered; FPT by stop_id
    for day in ("saturday", "sunday"):
        t3 = tt.trip(f"T3_{day}")
        assert t3.service_id == day and [s.station for s in t3.stops] == ["JAM", "FPT"]
        assert t3.first_departure_s == 25 * 3600 + 600
    with pytest.raises(KeyError):
        tt.trip("H1")                                     # other route


def test_dir_and_zip_give_identical_files(tmp_path, gtfs_feed):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert convert_cli(gtfs_feed(tmp_path / "a"), tmp_path / "a.csv") == 0
    assert convert_cli(gtfs_feed(tmp_path / "b", as_zip=True), tmp_path / "b.csv") == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.parametrize("route", ["1", "BAB", "bab", "babylon branch"])
def test_route_by_id_or_name(tmp_path, gtfs_feed, line, route):
    conv = convert_route(gtfs_feed(tmp_path), route, line)
    assert conv.routes == ["1"] and len(conv.timetable) == 4


def test_other_route(tmp_path, gtfs_feed, line):
    conv = convert_route(gtfs_feed(tmp_path), "Hempstead Branch", line)
    assert [t.trip_id for t in conv.timetable.trips] == ["H1"]


# ---------------------------------------------------------------- bad feeds: exit 2, file named

def _fails(tmp_path, feed, capsys, *needles, route="BAB"):
    out = tmp_path / "out.csv"
    assert convert_cli(feed, out, route=route) == 2
    err = capsys.readouterr().err
    for n in needles:
        assert n in err, err
    assert not out.exists()
    assert len(err.strip().splitlines()) == 1
    return err


@pytest.mark.parametrize("as_zip", [False, True])
def test_missing_file(tmp_path, gtfs_feed, capsys, as_zip):
    feed = gtfs_feed(tmp_path, {"stop_times.txt": None}, as_zip=as_zip)
    _fails(tmp_path, feed, capsys, "stop_times.txt", "missing file")


def test_missing_calendar_files(tmp_path, gtfs_feed, capsys):
    feed = gtfs_feed(tmp_path, {"calendar.txt": None, "calendar_dates.txt": None})
    _fails(tmp_path, feed, capsys, "calendar.txt and/or calendar_dates.txt")


def test_calendar_dates_alone_is_enough(tmp_path, gtfs_feed, line):
    cd = FEED["calendar_dates.txt"] + "WK,20220705,1\nWE,20220709,1\nWE,20220710,1\n"
    conv = convert_route(gtfs_feed(tmp_path, {"calendar.txt": None, "calendar_dates.txt": cd}),
                         "BAB", line)
    # Saturdays: WE (2 dates) beats the one-date special CD on the tie of one Saturday each
    assert sorted(t.trip_id for t in conv.timetable.trips) == ["T1", "T2", "T3_saturday", "T3_sunday"]
    assert conv.chosen["weekday"].date.isoformat() == "2022-07-05"     # 07-04 is a holiday


def test_weekend_service_on_holiday_weekdays_stays_out_of_the_weekday(tmp_path, gtfs_feed, line, capsys):
    # the operator's way: every service dated by calendar_dates.txt alone; the weekend service
    # also runs on two holiday Mondays (Memorial Day, Independence Day) where WK does not run
    import datetime as dt
    rows, d = [], dt.date(2022, 5, 2)
    while d <= dt.date(2022, 7, 31):
        sid = "WE" if d.weekday() >= 5 or d in (dt.date(2022, 5, 30), dt.date(2022, 7, 4)) else "WK"
        rows.append(f"{sid},{d.strftime('%Y%m%d')},1\n")
        d += dt.timedelta(days=1)
    cd = "service_id,date,exception_type\nCD,20220702,1\n" + "".join(rows)
    feed = gtfs_feed(tmp_path, {"calendar.txt": None, "calendar_dates.txt": cd})
    out = tmp_path / "bab.csv"
    assert convert_cli(feed, out) == 0
    msg = capsys.readouterr().out
    tt = load_timetable(out, line)
    weekday = sorted(t.trip_id for t in tt.trips if t.service_id == "weekday")
    assert weekday == ["T1", "T2"]                       # no weekend trip T3 on weekdays
    assert "weekday: 2022-05-02 (Monday), services WK" in msg
    assert "saturday: 2022-05-07 (Saturday), services WE" in msg
    # asking for the holiday gives its (weekend) service as the weekday, and says so
    assert run(["timetable", "from-gtfs", str(feed), "--route", "BAB", "--line", "babylon",
                "--out", str(tmp_path / "h.csv"), "--date", "2022-07-04"]) == 0
    msg = capsys.readouterr().out
    assert "weekday: 2022-07-04 (Monday), services WE [--date]" in msg
    tt = load_timetable(tmp_path / "h.csv", line)
    assert sorted(t.trip_id for t in tt.trips if t.service_id == "weekday") == ["T3_weekday"]


def test_a_date_selects_a_special_service(tmp_path, gtfs_feed, line):
    import datetime as dt
    conv = convert_route(gtfs_feed(tmp_path), "BAB", line, dates={"saturday": dt.date(2022, 7, 2)})
    assert conv.chosen["saturday"].services == ("CD", "WE")
    assert {t.trip_id for t in conv.timetable.trips if t.service_id == "saturday"} == {"T5", "T3_saturday"}


@pytest.mark.parametrize("date, msg", [("2022-13-01", "YYYY-MM-DD"), ("holiday=2022-07-04", "day type"),
                                        ("2030-01-07", "no service of the feed runs on 2030-01-07")])
def test_bad_dates(tmp_path, gtfs_feed, capsys, date, msg):
    assert run(["timetable", "from-gtfs", str(gtfs_feed(tmp_path)), "--route", "BAB", "--line", "babylon",
                "--out", str(tmp_path / "x.csv"), "--date", date]) == 2
    err = capsys.readouterr().err
    assert "--date" in err and msg in err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("as_zip", [False, True])
def test_missing_column(tmp_path, gtfs_feed, capsys, as_zip):
    st = FEED["stop_times.txt"].replace("trip_id,arrival_time,departure_time", "trip_id,arrival_time,dep")
    feed = gtfs_feed(tmp_path, {"stop_times.txt": st}, as_zip=as_zip)
    _fails(tmp_path, feed, capsys, "stop_times.txt", "missing column departure_time")


def test_bad_time_names_the_line(tmp_path, gtfs_feed, capsys):
    st = FEED["stop_times.txt"].replace("T1,08:09:00", "T1,8h09")
    _fails(tmp_path, gtfs_feed(tmp_path, {"stop_times.txt": st}), capsys, "stop_times.txt", "line 4",
           "HH:MM:SS")


def test_bad_calendar_flag(tmp_path, gtfs_feed, capsys):
    cal = FEED["calendar.txt"].replace("WE,0,0,0,0,0,1,1", "WE,0,0,0,0,0,yes,1")
    _fails(tmp_path, gtfs_feed(tmp_path, {"calendar.txt": cal}), capsys, "calendar.txt", "line 3")


def test_unknown_route(tmp_path, gtfs_feed, capsys):
    _fails(tmp_path, gtfs_feed(tmp_path), capsys, "--route", "'Montauk'", "BAB", route="Montauk")


def test_no_trip_on_the_line(tmp_path, gtfs_feed, capsys):
    stops = FEED["stops.txt"].replace("JAM,Jamaica", "JJJ,Jamaica Center")
    stops = stops.replace(",Lynbrook,", ",Lynn,").replace("RVC,Rockville", "XXX,Rockvil").replace(
        "BALDWIN", "BALD").replace("FPT,,Freeport", "F9,,Free")
    _fails(tmp_path, gtfs_feed(tmp_path, {"stops.txt": stops}), capsys, "no trip of route")


def test_feed_not_found_or_not_a_zip(tmp_path, capsys):
    _fails(tmp_path, tmp_path / "nowhere", capsys, "nowhere", "not found")
    bad = tmp_path / "feed.csv"
    bad.write_text("not a zip\n")
    _fails(tmp_path, bad, capsys, "feed.csv", "not a zip")


def test_service_missing_from_calendars(tmp_path, gtfs_feed, capsys):
    trips = FEED["trips.txt"] + "1,NOPE,T9,0\n"
    _fails(tmp_path, gtfs_feed(tmp_path, {"trips.txt": trips}), capsys, "trips.txt", "line 8", "NOPE")
