# Con Edison time-of-use energy rates as used by Allen (2022), case study 2.
# Source: Allen (2022) dissertation, Sec. 5.3.1 and Table 5.5 (periods and rates); see
# docs/data-sources.md.
# Times are local prevailing (wall-clock) time; a window [start, end) includes its start
# and excludes its end, so 22:00 exactly is off-peak.
# "weekday" means netsim.calendar.service_day_type(date) == "weekday": Monday-Friday except
# the six major holidays that run Sunday service (New Year's Day, Memorial Day, Independence
# Day, Labor Day, Thanksgiving, Christmas Day). Assumption: the utility's own holiday list is
# taken to be the same as the railway's Sunday-service holidays.
schema_version: 1
name: Con Edison time-of-use (Allen 2022, Table 5.5)
source: "Allen (2022), PhD dissertation, NJIT, Sec. 5.3.1 and Table 5.5"
currency: USD
default_period: off_peak
periods:
  - name: summer_peak
    energy_usd_per_kwh: 0.35          # Table 5.5
    windows:
      - {months: [6, 7, 8, 9], days: [weekday], start: "08:00", end: "22:00"}
  - name: winter_peak
    energy_usd_per_kwh: 0.17          # Table 5.5
    windows:
      - {months: [1, 2, 3, 4, 5, 10, 11, 12], days: [weekday], start: "08:00", end: "22:00"}
  - name: off_peak
    energy_usd_per_kwh: 0.013         # Table 5.5: "all other times"
    windows: []
