# The 6-car passenger train of Kim & Chien (2010) (docs/data-sources.md), Table 2 and the numerical example.
schema_version: 1
name: Kim & Chien 6-car
source: "Kim & Chien (2010) Table 2"
cars: 6
axles_per_car: 4                  # ASSUMPTION: n of Eq. 6 is not given; 4 axles is usual for EMU cars
car_length_m: 25.9                # ASSUMPTION: not given (only used for the train length)
empty_mass_kg: 217728.0           # 6 x 36,288 kg (80,000 lb) per car, Table 2
payload_kg:                       # Table 2 gives one car weight: taken as the loaded weight
  peak: 0.0
  offpeak: 0.0
rotating_mass_factor: 1.04        # ASSUMPTION: rho of Eq. 9 is not given; 1.04 as in Allen (2022)
max_speed_m_per_s: 29.1667        # V_M = 105 km/h (65 mi/h), Table 2
comfort:
  max_acceleration_m_per_s2: 1.47 # 0.15 g, Eq. 12 and Table 2
  max_deceleration_m_per_s2: 1.47 # 0.15 g, Eq. 13 and Table 2
traction:
  max_power_w: 2237100.0          # 3,000 hp ("2,237 kWh" in Table 2 is kW)
  efficiency: 0.82                # eta, p. 945
# no regenerative brake in this paper: braking energy is dissipated
adhesion:
  # Eq. 4: mu = 0.33 - 0.002 V with V in mi/h (the paper's notation)  ->  0.002 / 0.44704 per m/s
  model: linear
  mu_at_standstill: 0.33
  mu_slope_per_m_per_s: 0.0044739
  mu_min: 0.05
resistance:
  model: modified_davis
  # Table 2 prints "air drag coefficient 0.007"; the modified Davis K for conventional equipment is
  # 0.07 (AREA; Allen (2022) Table 5.1), and 0.007 would make air drag negligible. We use 0.07.
  k_aero: 0.07
auxiliary_power_w: 0.0
