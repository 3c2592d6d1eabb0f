"""The timetable CSV loader: every bad case rejected with its CSV line number; valid files round-trip."""

import re

import pytest

from netsim.foundation.errors import InputError
from netsim.line import load_line
from netsim.timetable import (MAX_LISTED_PROBLEMS, Stop, Timetable, Trip, format_time, load_timetable,
                              parse_time, timetable_csv, write_timetable)

HEADER = "service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time"

# a valid two-trip file (line numbers: header 1, rows 2..7)
GOOD = f"""{HEADER},vehicle,load
weekday,E1,eastbound,1,JAM,07:58:00,08:00:00,m7_10car,peak
weekday,E1,eastbound,2,LYN,08:08:30,08:09:00,m7_10car,peak
weekday,E1,eastbound,3,RVC,08:11:30,,m7_10car,peak
saturday,W1,westbound,1,SFD,,23:50:00,,
saturday,W1,westbound,2,WGH,23:52:00,23:52:30,,
saturday,W1,westbound,3,JAM,24:20:00,24:20:00,,
"""


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


def write(tmp_path, text, name="tt.csv", encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return p


def problems(tmp_path, line, text, **kw):
    """Load a bad file; return {line number: message} of the reported problems."""
    with pytest.raises(InputError) as e:
        load_timetable(write(tmp_path, text, **kw), line)
    msg = str(e.value)
    head = msg.splitlines()[0]
    n = int(re.search(r"(\d+) problems? in the timetable", head).group(1))
    listed = re.findall(r"^  line (\d+): (.*)$", msg, flags=re.M)
    assert len(listed) == min(n, MAX_LISTED_PROBLEMS)
    return {int(ln): m for ln, m in listed}, n


def only(tmp_path, line, text):
    found, n = problems(tmp_path, line, text)
    assert n == 1, found
    return next(iter(found.items()))


def edit(row_no, old, new, text=GOOD):
    """GOOD with `old` replaced by `new` on CSV line `row_no` (header = 1)."""
    rows = text.splitlines()
    assert old in rows[row_no - 1]
    rows[row_no - 1] = rows[row_no - 1].replace(old, new, 1)
    return "\n".join(rows) + "\n"


# ---------------------------------------------------------------- valid file

def test_good_file_loads_into_the_model(tmp_path, line):
    tt = load_timetable(write(tmp_path, GOOD), line)
    assert [t.trip_id for t in tt.trips] == ["E1", "W1"]
    e1 = tt.trip("E1")
    assert e1.stops[0] == Stop("JAM", 7 * 3600 + 58 * 60, 8 * 3600, 1)
    assert e1.stops[-1].departure_s is None and e1.last_arrival_s == 8 * 3600 + 11 * 60 + 30
    assert (e1.vehicle, e1.load, e1.direction_sign) == ("m7_10car", "peak", 1)
    assert [(lg.origin, lg.destination, lg.running_time_s) for lg in e1.legs()] == [
        ("JAM", "LYN", 510.0), ("LYN", "RVC", 150.0)]
    assert e1.stops[0].dwell_s == 120.0
    w1 = tt.trip("W1")
    assert w1.stops[0].arrival_s is None and w1.first_departure_s == 23 * 3600 + 50 * 60
    assert w1.stops[-1].arrival_s == 24 * 3600 + 20 * 60       # beyond 24:00:00, as in GTFS
    assert (w1.vehicle, w1.load, w1.direction_sign) == (None, None, -1)
    assert tt.by_service("saturday") == (w1,) and tt.by_service("sunday") == ()
    assert tt.service_ids == ("weekday", "saturday")


def test_round_trip_is_lossless_and_byte_stable(tmp_path, line):
    tt1 = load_timetable(write(tmp_path, GOOD), line)
    p2 = write_timetable(tt1, tmp_path / "out1.csv")
    tt2 = load_timetable(p2, line)
    assert tt2.trips == tt1.trips
    p3 = write_timetable(tt2, tmp_path / "out2.csv")
    assert p2.read_bytes() == p3.read_bytes()
    assert p2.read_text() == GOOD                 # GOOD is already in the writer's canonical form


def test_writer_normalises_and_omits_unused_optional_columns(tmp_path, line):
    text = (f"{HEADER}\n"
            " weekday , T , eastbound , 1 , JAM , , 8:00:00\n"
            "weekday,T,eastbound,2,LYN,8:09:00,\n")
    tt = load_timetable(write(tmp_path, text), line)
    assert timetable_csv(tt) == (f"{HEADER}\nweekday,T,eastbound,1,JAM,,08:00:00\n"
                                 "weekday,T,eastbound,2,LYN,08:09:00,\n")


def test_rows_in_any_order_are_sorted_by_stop_sequence(tmp_path, line):
    rows = GOOD.splitlines()
    text = "\n".join([rows[0], rows[3], rows[1], rows[2]]) + "\n"
    tt = load_timetable(write(tmp_path, text), line)
    assert [s.station for s in tt.trip("E1").stops] == ["JAM", "LYN", "RVC"]


def test_time_helpers():
    assert parse_time("00:00:00") == 0.0 and parse_time("25:01:02") == 25 * 3600 + 62
    assert format_time(25 * 3600 + 62) == "25:01:02"
    for bad in ("8:00", "08:60:00", "08:00:61", "aa:00:00", "48:00:00", "08:00:00.5"):
        with pytest.raises(ValueError):
            parse_time(bad)
    with pytest.raises(ValueError):
        format_time(1.5)


# ---------------------------------------------------------------- every bad case, with its line

def test_missing_column(tmp_path, line):
    text = GOOD.replace(",departure_time", "", 1)
    ln, msg = only(tmp_path, line, text)
    assert ln == 1 and "missing column: departure_time" in msg


def test_unknown_column(tmp_path, line):
    text = "\n".join(r + ",x" for r in GOOD.splitlines()).replace("load,x", "load,platform") + "\n"
    ln, msg = only(tmp_path, line, text)
    assert ln == 1 and "unknown column" in msg and "'platform'" in msg


def test_empty_file(tmp_path, line):
    ln, msg = only(tmp_path, line, "")
    assert ln == 1 and "empty file" in msg
    ln, msg = only(tmp_path, line, HEADER + "\n")
    assert ln == 1 and "no trips" in msg


def test_non_utf8_file(tmp_path, line):
    data = GOOD.replace("JAM,07:58", "J\xc5M,07:58").encode("latin-1")
    ln, msg = only(tmp_path, line, data)
    assert ln == 2 and "not UTF-8" in msg


def test_unknown_station(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(3, "LYN", "XYZ"))
    assert ln == 3 and "unknown station 'XYZ'" in msg


def test_bad_time_format(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(3, "08:08:30", "8.08"))
    assert ln == 3 and "arrival_time" in msg and "HH:MM:SS" in msg


def test_departure_before_arrival(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(3, "08:09:00", "08:08:00"))
    assert ln == 3 and "departure 08:08:00 before arrival 08:08:30" in msg


def test_times_going_backwards(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(4, "08:11:30", "08:05:00"))
    assert ln == 4 and "times go backwards" in msg and "RVC" in msg


def test_duplicate_stop_sequence(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(4, ",3,RVC", ",2,RVC"))
    assert ln == 4 and "duplicate stop_sequence 2" in msg and "line 3" in msg


def test_gapped_stop_sequence(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(4, ",3,RVC", ",4,RVC"))
    assert ln == 4 and "gap" in msg and "3 missing" in msg


def test_stop_sequence_must_start_at_1(tmp_path, line):
    text = edit(3, ",2,LYN", ",3,LYN", edit(2, ",1,JAM", ",2,JAM", edit(4, ",3,RVC", ",4,RVC")))
    ln, msg = only(tmp_path, line, text)
    assert ln == 2 and "1 missing" in msg


def test_trip_against_its_direction(tmp_path, line):
    text = edit(2, "eastbound", "westbound", edit(3, "eastbound", "westbound",
                                                  edit(4, "eastbound", "westbound")))
    ln, msg = only(tmp_path, line, text)
    assert ln == 3 and "runs against its direction" in msg


def test_trip_jumping_back(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(4, "RVC", "SAB"))
    assert ln == 4 and "jumps back" in msg and "LYN" in msg


def test_trip_with_one_stop(tmp_path, line):
    text = f"{HEADER}\nweekday,A,eastbound,1,JAM,,08:00:00\nweekday,B,eastbound,1,JAM,,09:00:00\n" \
           "weekday,B,eastbound,2,LYN,09:09:00,\n"
    ln, msg = only(tmp_path, line, text)
    assert ln == 2 and "at least 2 stops" in msg


def test_unknown_service_id(tmp_path, line):
    text = "\n".join(r.replace("saturday", "holiday") for r in GOOD.splitlines()) + "\n"
    found, n = problems(tmp_path, line, text)
    assert n == 3 and set(found) == {5, 6, 7}
    assert all("unknown service_id 'holiday'" in m for m in found.values())


def test_unknown_direction(tmp_path, line):
    text = "\n".join(r.replace("westbound", "down") for r in GOOD.splitlines()) + "\n"
    found, n = problems(tmp_path, line, text)
    assert set(found) == {5, 6, 7} and all("unknown direction 'down'" in m for m in found.values())


def test_inconsistent_direction_within_a_trip(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(6, "westbound", "eastbound"))
    assert ln == 6 and "direction 'eastbound' differs from 'westbound' on line 5" in msg


def test_inconsistent_vehicle_within_a_trip(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(3, "m7_10car", "kim_chien_6car"))
    assert ln == 3 and "vehicle 'kim_chien_6car' differs" in msg


def test_inconsistent_load_within_a_trip(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(4, "peak", "offpeak"))
    assert ln == 4 and "load 'offpeak' differs" in msg


def test_duplicate_trip_id_across_services(tmp_path, line):
    text = GOOD + "sunday,E1,eastbound,4,BWN,08:14:00,,m7_10car,peak\n"
    ln, msg = only(tmp_path, line, text)
    assert ln == 8 and "unique across services" in msg and "'weekday' (line 2)" in msg


def test_missing_intermediate_time_and_bad_last_departure(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(3, "08:09:00", ""))
    assert ln == 3 and "departure_time missing at LYN" in msg
    ln, msg = only(tmp_path, line, edit(4, "08:11:30,,", "08:11:30,08:12:00,"))
    assert ln == 4 and "last stop RVC" in msg


def test_wrong_number_of_fields(tmp_path, line):
    ln, msg = only(tmp_path, line, edit(6, ",,", ","))
    assert ln == 6 and "expected 9 fields, got 8" in msg


def test_several_problems_reported_together_in_line_order(tmp_path, line):
    text = edit(7, "JAM", "QQQ", edit(6, "23:52:00", "23:5x:00", edit(3, "08:09:00", "08:08:00")))
    text += "weekday,E1,eastbound,3,BWN,08:14:00,,m7_10car,peak\n"      # line 8: duplicate sequence
    found, n = problems(tmp_path, line, text)
    assert n == 4
    assert list(found) == [3, 6, 7, 8]
    assert "before arrival" in found[3] and "HH:MM:SS" in found[6]
    assert "unknown station 'QQQ'" in found[7] and "duplicate stop_sequence 3" in found[8]


def test_problem_list_is_capped(tmp_path, line):
    rows = [HEADER] + [f"weekday,T{i},eastbound,1,JAM,,08:{i:02d}:00" for i in range(30)]
    found, n = problems(tmp_path, line, "\n".join(rows) + "\n")
    assert n == 30 and len(found) == MAX_LISTED_PROBLEMS
    with pytest.raises(InputError) as e:
        load_timetable(tmp_path / "tt.csv", line)
    assert "... and 10 more" in str(e.value)


def test_missing_file(tmp_path, line):
    with pytest.raises(InputError, match="file not found"):
        load_timetable(tmp_path / "nope.csv", line)


def test_writer_rejects_fractional_seconds(tmp_path):
    tt = Timetable((Trip("T", "weekday", "eastbound",
                         (Stop("JAM", None, 0.5, 1), Stop("LYN", 500.0, None, 2))),))
    with pytest.raises(ValueError):
        write_timetable(tt, tmp_path / "x.csv")
