"""Small cases for the what-if tests: a short two-direction timetable (Jamaica - Rockville
Centre, 4 trips each way, 10 min apart), coasting plans (no DP), weekday only."""

from __future__ import annotations


from netsim.timetable import format_time

BASE_S = 8 * 3600


def small_timetable_csv(n: int = 4, headway_s: int = 600) -> str:
    rows = ["service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time,vehicle,load"]
    t = lambda s: format_time(BASE_S + s)  # noqa: E731
    for k in range(n):
        e = k * headway_s
        rows += [f"weekday,E{k},eastbound,1,JAM,,{t(e)},m7_10car,peak",
                 f"weekday,E{k},eastbound,2,LYN,{t(e + 510)},{t(e + 540)},m7_10car,peak",
                 f"weekday,E{k},eastbound,3,RVC,{t(e + 690)},,m7_10car,peak"]
        w = k * headway_s + 180
        rows += [f"weekday,W{k},westbound,1,RVC,,{t(w)},m7_10car,peak",
                 f"weekday,W{k},westbound,2,LYN,{t(w + 150)},{t(w + 180)},m7_10car,peak",
                 f"weekday,W{k},westbound,3,JAM,{t(w + 690)},,m7_10car,peak"]
    return "\n".join(rows) + "\n"


