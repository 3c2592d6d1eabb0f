# Candidate WESS sites for network mode: the 11 stations of the Babylon line (Jamaica - Seaford),
# chainages as data/lines/babylon.yaml (Wikipedia Babylon Branch mileposts,
# chainage_m = (milepost - 9.0) * 1609.344).
# Size bounds are ASSUMPTIONS: up to 6 MW (a braking 10-car M7 burns 5.7 MW at the median and
# 7.7 MW at most in the no-WESS Babylon simulation, so 6 MW covers most of one train's braking)
# and 100 kWh (2.5 stops of a loaded 10-car M7 from 80 km/h, ~39 kWh each; see
# data/networks/babylon_wess_example.yaml). No minimum size.
schema_version: 1
defaults: {max_energy_kwh: 100, max_power_kw: 6000, min_energy_kwh: 0, min_power_kw: 0}
sites:
  - {name: Jamaica,          chainage_m: 0.0}
  - {name: St. Albans,       chainage_m: 4506.2}
  - {name: Valley Stream,    chainage_m: 11426.3}
  - {name: Lynbrook,         chainage_m: 14001.3}
  - {name: Rockville Centre, chainage_m: 16576.2}
  - {name: Baldwin,          chainage_m: 19794.9}
  - {name: Freeport,         chainage_m: 21887.1}
  - {name: Merrick,          chainage_m: 24623.0}
  - {name: Bellmore,         chainage_m: 26393.2}
  - {name: Wantagh,          chainage_m: 28163.5}
  - {name: Seaford,          chainage_m: 30094.7}
