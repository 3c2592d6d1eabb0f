# Example WESS for the Babylon network (`--wess data/networks/babylon_wess_example.yaml`).
#
# Sites: the dissertation's case study 2 (Allen 2022, Tables 5.9-5.12) selects WESS at
# segments 2, 5 and 7; here each sits at the segment's eastern station (ASSUMPTION: the
# dissertation puts a WESS "at the station"; which end is not stated):
#   segment 2 St. Albans - Valley Stream -> Valley Stream (MP 16.1, 11,426 m)
#   segment 5 Rockville Centre - Baldwin -> Baldwin (MP 21.3, 19,795 m)
#   segment 7 Freeport - Merrick -> Merrick (MP 24.3, 24,623 m)
# Power 2,400 kW: the LIRR flywheel WESS pilot (West Hempstead, 2.4 MW; docs/data-sources.md).
# Energy 40 kWh: ASSUMPTION, about one stop of a loaded 10-car M7 (~700 t) from 80 km/h:
#   0.5 * 700e3 kg * (22.2 m/s)^2 * 0.82 (regeneration coefficient) = 141 MJ = 39 kWh.
# Efficiencies 0.95 each way: ASSUMPTION giving the 90 % round trip that the
#   dissertation's Table 2.3 lists for flywheels.
# SoC window 0.1-0.9, start 0.5: ASSUMPTION.
# Thresholds: charge above 860 V (40 V above the 820 V no-load voltage, below the 900 V
#   train limit), discharge below 780 V: ASSUMPTION (voltage-threshold control).
schema_version: 1
replace: true          # these replace the network's own WESS (babylon.yaml has none)
wess:
  - {name: WESS Valley Stream, chainage_m: 11426, energy_kwh: 40, power_kw: 2400, charge_efficiency: 0.95, discharge_efficiency: 0.95, soc_min: 0.1, soc_max: 0.9, soc_initial: 0.5, charge_threshold_v: 860, discharge_threshold_v: 780}
  - {name: WESS Baldwin,       chainage_m: 19795, energy_kwh: 40, power_kw: 2400, charge_efficiency: 0.95, discharge_efficiency: 0.95, soc_min: 0.1, soc_max: 0.9, soc_initial: 0.5, charge_threshold_v: 860, discharge_threshold_v: 780}
  - {name: WESS Merrick,       chainage_m: 24623, energy_kwh: 40, power_kw: 2400, charge_efficiency: 0.95, discharge_efficiency: 0.95, soc_min: 0.1, soc_max: 0.9, soc_initial: 0.5, charge_threshold_v: 860, discharge_threshold_v: 780}
