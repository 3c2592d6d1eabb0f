"""The two-train timetables load, and their intended timings hold for our TPS (flat-out runs)."""

import numpy as np
import pytest

from netsim.driving import flat_out_plan, run_profile
from netsim.line import load_line
from netsim.timetable import load_timetable
from netsim.vehicle import load_vehicle, train_params


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


@pytest.fixture(scope="module")
def tp():
    return train_params(load_vehicle("data/vehicles/m7_10car.yaml"), "peak")


def _phases(tp, line, a, b, t0):
    """(start, end) [s of day] of the accelerate and brake regimes of a flat-out run from t0."""
    res = run_profile(tp, line.path(a, b), flat_out_plan(), record=True)
    arr = res.arrays()
    t, reg = arr["time_s"] + t0, arr["regime"]
    out = {}
    for name in ("accelerate", "brake"):
        idx = np.flatnonzero(reg == name)
        out[name] = (float(t[idx[0]]), float(t[idx[-1] + 1]))
    return out, res.running_time_s


def _overlap(p, q):
    return max(0.0, min(p[1], q[1]) - max(p[0], q[0]))


@pytest.mark.parametrize("name, expected_overlap_s", [
    ("two_train_sync", (20.0, 30.0)), ("two_train_sync_shifted", (0.0, 0.0))])
def test_sync_cases(line, tp, name, expected_overlap_s):
    tt = load_timetable(f"timetables/{name}.csv", line)
    e, w = tt.trip("SYNC-E"), tt.trip("SYNC-W")
    assert (e.direction, e.origin, e.destination) == ("eastbound", "LYN", "RVC")
    assert (w.direction, w.origin, w.destination) == ("westbound", "RVC", "LYN")
    pe, te = _phases(tp, line, "LYN", "RVC", e.first_departure_s)
    pw, tw = _phases(tp, line, "RVC", "LYN", w.first_departure_s)
    # the schedules are the flat-out times rounded up to the second
    assert e.legs()[0].running_time_s == np.ceil(te) and w.legs()[0].running_time_s == np.ceil(tw)
    ov = _overlap(pe["brake"], pw["accelerate"])
    lo, hi = expected_overlap_s
    assert lo <= ov <= hi, ov
    if name == "two_train_sync_shifted":   # nothing of the westbound run meets the eastbound one
        assert w.first_departure_s - e.last_arrival_s >= 240


def test_follow_case_follower_meets_a_red_signal(line, tp):
    tt = load_timetable("timetables/two_train_follow.csv", line)
    lead, fol = tt.trip("FOLLOW-1"), tt.trip("FOLLOW-2")
    assert fol.first_departure_s - lead.first_departure_s == 60
    assert [s.station for s in lead.stops] == [s.station for s in fol.stops] == ["JAM", "LYN"]
    # the first block past Jamaica ends at the first signal; the leader's tail clears it only
    # after the follower's scheduled departure, so the follower is held at the Jamaica signal
    first_signal_m = next(b for b in line.block_boundaries_m() if b > 0)
    assert first_signal_m == pytest.approx(1126.55, abs=0.1)
    res = run_profile(tp, line.path("JAM", "LYN"), flat_out_plan(), record=True)
    arr = res.arrays()
    i = int(np.searchsorted(arr["position_m"], first_signal_m + tp.length_m))
    clear_s = float(arr["time_s"][i])
    assert 65 <= clear_s <= 80, clear_s
    assert lead.first_departure_s + clear_s > fol.first_departure_s


@pytest.mark.parametrize("name", ["babylon_2022", "two_train_sync", "two_train_sync_shifted",
                                  "two_train_follow"])
def test_bundled_files_are_in_the_writers_canonical_form(line, name):
    from netsim.timetable import timetable_csv
    path = f"timetables/{name}.csv"
    with open(path, encoding="utf-8", newline="") as fh:
        assert timetable_csv(load_timetable(path, line)) == fh.read()


def test_line_may_be_given_as_a_path():
    tt = load_timetable("timetables/two_train_sync.csv", "data/lines/babylon.yaml")
    assert len(tt) == 2
