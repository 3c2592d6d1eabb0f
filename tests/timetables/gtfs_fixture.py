"""A small GTFS feed the tests write themselves (LIRR-like: numeric stop_id, codes in stop_code)."""

import zipfile

FEED = {
    "agency.txt": """agency_id,agency_name,agency_url,agency_timezone
LI,Test Rail Road,https://example.org,America/New_York
""",
    # 1 by stop_code; 2 by name (no code); 3 by code; 4 by name, other case; 5 not on the line;
    # 6 a platform of 3 (parent_station); FPT by stop_id
    "stops.txt": """stop_id,stop_code,stop_name,stop_lat,stop_lon,parent_station
1,JAM,Jamaica,40.699608,-73.808530,
2,,Lynbrook,40.656058,-73.676071,
3,RVC,Rockville Centre,40.658318,-73.646549,
4,,BALDWIN,40.656732,-73.607162,
5,NYK,Penn Station,40.750046,-73.992358,
6,,Rockville Centre track 2,40.658318,-73.646549,3
FPT,,Freeport Station,40.657458,-73.582324,
""",
    "routes.txt": """route_id,agency_id,route_short_name,route_long_name,route_type
1,LI,BAB,Babylon Branch,2
2,LI,HEM,Hempstead Branch,2
""",
    "trips.txt": """route_id,service_id,trip_id,direction_id
1,WK,T1,0
1,WK,T2,1
1,WE,T3,0
1,WK,T4,0
2,WK,H1,0
1,CD,T5,0
""",
    "stop_times.txt": """trip_id,arrival_time,departure_time,stop_id,stop_sequence
T1,07:40:00,07:40:00,5,1
T1,07:58:00,08:00:00,1,2
T1,08:09:00,08:09:30,2,3
T1,08:12:00,08:12:30,3,4
T1,08:15:00,08:15:30,4,5
T1,08:30:00,08:30:00,99,6
T2,17:00:00,17:00:00,4,1
T2,17:03:00,17:03:30,6,2
T2,17:06:00,17:06:30,2,3
T2,17:15:00,17:17:00,1,4
T2,17:35:00,17:35:00,5,5
T3,25:10:00,25:10:00,1,10
T3,25:30:00,25:30:00,FPT,20
T4,06:00:00,06:00:00,5,1
T4,06:20:00,06:20:00,1,2
H1,09:00:00,09:00:00,1,1
H1,09:09:00,09:09:00,2,2
T5,12:00:00,12:00:00,1,1
T5,12:09:00,12:09:00,2,2
""",
    "calendar.txt": """service_id,monday,tuesday,wednesday,thursday,friday,saturday,sunday,start_date,end_date
WK,1,1,1,1,1,0,0,20220101,20221231
WE,0,0,0,0,0,1,1,20220101,20221231
""",
    "calendar_dates.txt": """service_id,date,exception_type
CD,20220702,1
WK,20220704,2
""",
}


def write_feed(root, files=None, *, as_zip=False, folder=""):
    """Write the feed (or a modified copy: files maps name -> text, or None to leave it out)."""
    content = dict(FEED)
    for k, v in (files or {}).items():
        if v is None:
            content.pop(k, None)
        else:
            content[k] = v
    if as_zip:
        path = root / "feed.zip"
        with zipfile.ZipFile(path, "w") as z:
            for name, text in content.items():
                z.writestr(folder + name, text)
        return path
    path = root / "feed"
    path.mkdir()
    for name, text in content.items():
        (path / name).write_text(text, encoding="utf-8")
    return path

