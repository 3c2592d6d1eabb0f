# LIRR Babylon Branch, Jamaica - Seaford, at milepost chainages.
# Stations by LIRR code (MTA LIRR GTFS stops.txt); chainage_m = (milepost - 9.0) x 1609.344, mileposts from Long Island City
#   (Wikipedia "Babylon Branch" route map; sources: docs/data-sources.md).
# Gradients: Allen (2022) Table 5.4 average gradient per segment (the only grade source found).
#   ASSUMPTION: the table gives magnitudes; we take them as rising eastbound (increasing chainage),
#   so westbound trains see them falling. The branch is on viaduct/embankment; no track chart found.
# Speed limit: 120 km/h maximum operating speed (Table 5.6); ASSUMPTION: no lower civil limits
#   (no speed-limit chart was found).
# Signalling: ASSUMPTION fixed blocks of at most 1,500 m between stations (no signal plan found).
schema_version: 1
name: Babylon Branch (Jamaica - Seaford), milepost chainages
source: "Wikipedia Babylon Branch mileposts; Allen (2022) Table 5.4 gradients"
tracks: 2                      # double track, one per direction, 750 V DC top-contact third rail
stations:
  - {code: JAM, name: Jamaica, chainage_m: 0.0}
  - {code: SAB, name: St. Albans, chainage_m: 4506.2}
  - {code: VSM, name: Valley Stream, chainage_m: 11426.3}
  - {code: LYN, name: Lynbrook, chainage_m: 14001.3}
  - {code: RVC, name: Rockville Centre, chainage_m: 16576.2}
  - {code: BWN, name: Baldwin, chainage_m: 19794.9}
  - {code: FPT, name: Freeport, chainage_m: 21887.1}
  - {code: MRK, name: Merrick, chainage_m: 24623.0}
  - {code: BMR, name: Bellmore, chainage_m: 26393.2}
  - {code: WGH, name: Wantagh, chainage_m: 28163.5}
  - {code: SFD, name: Seaford, chainage_m: 30094.7}
gradients:                     # grade_permille = Table 5.4 % x 10, segment by segment
  - {start_m: 0.0, grade_permille: 7.00}    # segment 1 JAM-SAB: 0.7 %
  - {start_m: 4506.2, grade_permille: 0.02}    # segment 2 SAB-VSM: 0.002 %
  - {start_m: 11426.3, grade_permille: 3.60}    # segment 3 VSM-LYN: 0.36 %
  - {start_m: 14001.3, grade_permille: 0.30}    # segment 4 LYN-RVC: 0.03 %
  - {start_m: 16576.2, grade_permille: 0.20}    # segment 5 RVC-BWN: 0.02 %
  - {start_m: 19794.9, grade_permille: 1.00}    # segment 6 BWN-FPT: 0.1 %
  - {start_m: 21887.1, grade_permille: 0.80}    # segment 7 FPT-MRK: 0.08 %
  - {start_m: 24623.0, grade_permille: 0.70}    # segment 8 MRK-BMR: 0.07 %
  - {start_m: 26393.2, grade_permille: 1.30}    # segment 9 BMR-WGH: 0.13 %
  - {start_m: 28163.5, grade_permille: 0.14}    # segment 10 WGH-SFD: 0.014 %
speed_limits:
  - {start_m: 0.0, limit_kmh: 120.0}
signalling:
  block_length_m: 1500.0
