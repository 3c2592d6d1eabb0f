# Bombardier M7 electric multiple unit, 10-car train (LIRR).
# Sources: Allen (2022) dissertation Tables 5.1 and 5.6 and its Appendix listing;
# Wikipedia "M7 (railcar)" for car length. Values marked ASSUMPTION were not found in a source.
schema_version: 1
name: M7 10-car
source: "Allen (2022) Tables 5.1/5.6; docs/data-sources.md"
cars: 10
axles_per_car: 4
car_length_m: 25.9                # 85 ft
empty_mass_kg: 630450.0           # 10 x 63,045 kg per car (Table 5.1)
payload_kg:
  peak: 122727.0                  # 1,500 passengers x 82 kg (Table 5.1)
  offpeak: 61364.0                # 750 passengers x 82 kg
rotating_mass_factor: 1.04        # Table 5.1
max_speed_m_per_s: 33.0           # Table 5.1 (120 km/h operating limit: Table 5.6)
comfort:
  max_acceleration_m_per_s2: 0.9  # Table 5.1 (Table 5.6: 3.2 km/h/s = 0.89 m/s^2)
  max_deceleration_m_per_s2: 1.3  # Table 5.1 (Table 5.6: 4.8 km/h/s = 1.33 m/s^2)
traction:
  # 40 motors x 265 hp = 10,600 hp (Table 5.1); as in 000 Eq. 3 and the Appendix listing, the
  # rating is the power drawn and the wheel gets efficiency x rating.
  max_power_w: 7904419.0
  efficiency: 0.82                # transmission efficiency (Appendix listing; 000 p. 945)
regenerative_braking:
  # ASSUMPTION: electric brake up to about the traction rating (8 MW at the shoe) and 1 MN,
  # fading out below 2 m/s; friction brakes blend in for the rest. Allen's model has no limit.
  max_power_w: 8.0e6
  max_force_n: 1.0e6
  min_speed_m_per_s: 2.0
  efficiency: 0.82                # regeneration coefficient (Table 5.1, Eq. 4.19)
braking:
  # ASSUMPTION: blended braking (the M7's brake control blends the regenerative brake with the
  # friction brake, electric first); not stated in Allen (2022). false would mean the electric
  # brake acts only when it can give the whole demanded rate (docs/tps.md).
  blended: true
adhesion:
  # Appendix listing: mu = 0.3 - 0.002413 V[mph]  ->  slope 0.002413 / 0.44704 per m/s
  model: linear
  mu_at_standstill: 0.30
  mu_slope_per_m_per_s: 0.0053977
  mu_min: 0.05
resistance:
  model: modified_davis           # Kim & Chien (2010) Eq. 6 (not the AAR form of Allen 2022 Eq. 4.2; docs/data-sources.md)
  k_aero: 0.07                    # air resistance coefficient (Table 5.1)
# ASSUMPTION: HVAC and lighting about 30 kW per car (not found in a source; docs/data-sources.md).
auxiliary_power_w: 300000.0
# Electrical limits at the shoe (applied by the network supply):
# ASSUMPTION: line-current limit 11 kA, the rating plus auxiliaries (8.2 MW) at the nominal
# 750 V (the M7's own setting was not found; docs/data-sources.md). Below ~750 V the train
# cannot draw its full rating; a full-power M7 would draw over 10 kA at 750 V.
max_line_current_a: 11000.0
# ASSUMPTION: traction cuts out at 500 V, EN 50163 Umin1 (lowest permanent voltage) for 750 V DC (the M7's relay
# setting was not found); the network's power ramp from 600 V ends here.
low_voltage_cutout_v: 500.0
