# LIPA Rate 285 (large general service, primary voltage, time-of-use), effective 2022-05-01
# to 2024-04-30. Source: OpenEI Utility Rate Database entry for LIPA Rate 285 (see
# docs/data-sources.md). Only the time-of-use DEMAND charges were collected from it: the
# energy rates of Rate 285 are deliberately left out (not invented); pricing energy with this
# tariff is an error, use it for demand charges.
#
# Each demand period has a base rate and an adjustment (the "+$1.80" / "+$0.44" of the URDB
# entry); the charge per kW is their sum.
# Billing interpretation (assumption, the usual reading of a TOU demand tariff): for every
# calendar month and every demand period, the charge is rate x the maximum, over the month,
# of the 15-minute average demand [kW] in that period's hours; the periods are billed
# separately and added. Demand intervals are aligned to the clock (:00, :15, :30, :45).
# "weekday" means netsim.calendar.service_day_type(date) == "weekday" (Mon-Fri except the
# six Sunday-service holidays). Assumption: weekends and those holidays are off-peak all day
# ($0/kW), since the source gives peak windows for weekdays only.
schema_version: 1
name: LIPA Rate 285 (primary, TOU demand charges, 2022)
source: "OpenEI URDB, LIPA Rate 285, effective 2022-05-01 to 2024-04-30"
currency: USD
energy_unpriced: true              # the bundled file has demand charges only (energy: see its header)
default_period: off_peak
demand:
  interval_min: 15                    # assumption: 15-minute demand interval
  billing_period: month
periods:
  - name: summer_peak
    demand_usd_per_kw: 26.85          # URDB: Jun-Sep weekdays 10:00-22:00
    demand_adjustment_usd_per_kw: 1.80
    windows:
      - {months: [6, 7, 8, 9], days: [weekday], start: "10:00", end: "22:00"}
  - name: shoulder
    demand_usd_per_kw: 6.58           # URDB: Jun-Sep weekdays 07-10 and 22-23; Oct-May weekdays 07-23
    demand_adjustment_usd_per_kw: 0.44
    windows:
      - {months: [6, 7, 8, 9], days: [weekday], start: "07:00", end: "10:00"}
      - {months: [6, 7, 8, 9], days: [weekday], start: "22:00", end: "23:00"}
      - {months: [1, 2, 3, 4, 5, 10, 11, 12], days: [weekday], start: "07:00", end: "23:00"}
  - name: off_peak
    demand_usd_per_kw: 0.0            # URDB: 23:00-07:00 (and, by assumption, weekends/holidays)
    windows: []
