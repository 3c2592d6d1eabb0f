import datetime as dt

from netsim.foundation.calendar import day_type_counts, service_day_type


def test_2022_day_types():
    # 2022: 260 Mon-Fri minus 4 weekday holidays; 53 Saturdays minus New Year's Day;
    # 52 Sundays plus those 5 holidays (Christmas 2022 is a Sunday already).
    assert day_type_counts(2022) == {"weekday": 256, "saturday": 52, "sunday": 57}


def test_holidays_run_sunday_service():
    assert service_day_type(dt.date(2022, 11, 24)) == "sunday"  # Thanksgiving
    assert service_day_type(dt.date(2022, 11, 25)) == "weekday"
