# DC traction supply of the LIRR Babylon line, Jamaica (chainage 0) - Seaford.
#
# Chainage: chainage_m = (milepost - 9.0) * 1609.344, mileposts from the Wikipedia
# "Babylon Branch" route map (sources: docs/data-sources.md): Jamaica MP 9.0 = 0 m,
# Seaford MP 27.7 = 30,095 m.  Stations (m): JAM 0, SAB 4,506, VSM 11,426, LYN 14,001,
# RVC 16,576, BWN 19,795, FPT 21,887, MRK 24,623, BMR 26,393, WGH 28,164, SFD 30,095.
#
# What is known and what is assumed:
# * 750 V DC top-contact third rail, double track, one per direction (public fact).
# * Substation positions, ratings and rectifier types were NOT found.  LIRR has 104
#   substations over roughly 150 electrified route-miles, i.e. about one every 2.4 km.
#   ASSUMPTION: 13 substations between Jamaica and Seaford, on average one every 2.5 km
#   (spacing 1.8-2.9 km: the three named sites fix the sites east of Lynbrook; the line
#   west of Valley Stream, run non-stop, gets the widest spacing, 2.85 km).
# * Named substations on or near this corridor (docs/data-sources.md): Meadowbrook (Freeport),
#   Bellmore, Ocean Avenue.  Meadowbrook and Bellmore are placed at the Freeport and
#   Bellmore stations.  ASSUMPTION: Ocean Avenue is placed at Lynbrook (its site was not
#   found; Lynbrook is the one gap of the grid where it plausibly fits).  All other names
#   are the nearest locality, and their sites are assumptions.
# * Diode rectifiers (not reversible): the US norm (docs/data-sources.md).
# * No-load voltage 820 V: ASSUMPTION inside the 790-835 V range typical of 750 V
#   systems (literature values, docs/data-sources.md).
# * Rectifier regulation curve V_out = E - R_s I with R_s = 0.025 Ohm: ASSUMPTION inside the
#   typical 20-35 mOhm (AC supply, transformer and rectifier together).  Only part of it is
#   loss: a diode rectifier's regulation is mostly commutation reactance, which drops the
#   voltage without dissipating energy (docs/data-sources.md).  loss_resistance_ohm 0.005:
#   ASSUMPTION, 2.6 % loss at 4 kA and 740 V (rectifier + transformer efficiency ~97-99 %,
#   data notes); the other 0.020 Ohm is lossless regulation.
# * Feeders 0.001 Ohm per substation: ASSUMPTION (e.g. four 500 mm^2 copper cables in
#   parallel, 0.037 Ohm/km each, about 55 m to the rail and 55 m back); not found for LIRR.
# * Third rail 0.014 Ohm/km: a 150 lb/yd steel rail of about 0.0094 m^2 at about
#   0.13 uOhm m: 0.13e-6 / 0.0094 * 1000 = 0.0138 Ohm/km (docs/data-sources.md; ASSUMPTION on the
#   rail section, which was not found for LIRR).
# * Return 0.015 Ohm/km per track: both running rails of a track together, R ~ 0.9/p Ohm/km
#   for rails of p = 60 kg/m (Techniques de l'Ingenieur TRP3000 s. 6; rail steel at
#   0.2-0.25 uOhm m gives 0.013-0.016 Ohm/km for the pair; docs/data-sources.md; ASSUMPTION on
#   the rail weight).  The earlier 0.0075 Ohm/km halved it by mistake.
# * The running rails of both tracks are cross-bonded (data notes: the usual practice):
#   modelled as one common return of 0.015 / 2 Ohm/km along the line (bonds assumed close
#   enough to treat as continuous).
# * No track-paralleling huts: their sites were not found (add them under
#   track_paralleling_huts; docs/validation.md shows the effect of one midway between each
#   pair of substations).
# * Train voltage limits, EN 50163 for 750 V DC: Umax1 = 900 V (highest permanent) is
#   where regeneration is clamped (its excess burnt in the braking resistors);
#   Umin1 = 500 V (lowest permanent) is where traction power reaches zero.
#   ASSUMPTION: traction power starts to fall linearly at 600 V (current_limit_start_v);
#   the M7's own curve was not found.
# * No WESS here: add or replace them with a separate file (`--wess FILE`, e.g.
#   babylon_wess_example.yaml).
schema_version: 1
name: babylon
nominal_voltage_v: 750            # LIRR third rail (public fact)
line_start_m: 0                   # Jamaica (MP 9.0)
line_end_m: 30095                 # Seaford (MP 27.7)
tracks: 2                         # 0 = eastbound, 1 = westbound
conductors:
  third_rail_ohm_per_km: 0.014    # ASSUMPTION, see header
  return_ohm_per_km: 0.015        # per track, both rails (TRP3000; rail weight ASSUMED), see header
  return_cross_bonded: true       # both tracks' running rails bonded (usual practice)
train_limits:
  max_voltage_v: 900              # EN 50163 Umax1
  current_limit_start_v: 600      # ASSUMPTION
  min_voltage_v: 500              # EN 50163 Umin1
# sites: ASSUMPTION unless noted; all diode, 820 V, regulation 25 mOhm of which 5 mOhm loss,
# feeders 1 mOhm (ASSUMPTIONS, see header)
substations:
  - {name: Jamaica,           chainage_m: 0,     no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Hollis,            chainage_m: 2850,  no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: St. Albans,        chainage_m: 5700,  no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Rosedale,          chainage_m: 8550,  no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Valley Stream,     chainage_m: 11400, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Ocean Avenue,      chainage_m: 14001, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}  # named (docs/data-sources.md); placed at Lynbrook: ASSUMPTION
  - {name: Rockville Centre,  chainage_m: 16576, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Baldwin,           chainage_m: 19250, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Meadowbrook,       chainage_m: 21887, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}  # named (docs/data-sources.md): Freeport, MP 22.6
  - {name: Merrick,           chainage_m: 24150, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Bellmore,          chainage_m: 26393, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}  # named (docs/data-sources.md): Bellmore, MP 25.4
  - {name: Wantagh,           chainage_m: 28250, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
  - {name: Seaford,           chainage_m: 30095, no_load_voltage_v: 820, source_resistance_ohm: 0.025, loss_resistance_ohm: 0.005, feeder_resistance_ohm: 0.001, reversible: false}
wess: []
track_paralleling_huts: []
