# LIRR Babylon Branch as modelled by Allen (2022): Table 5.4 segment lengths.
# Stations by LIRR code (MTA LIRR GTFS stops.txt); segment lengths of Table 5.4 read as METRES
#   (labelled ft, but they sum to 29,853 and the line is 30.1 km; docs/data-sources.md).
# Gradients: Allen (2022) Table 5.4 average gradient per segment (the only grade source found).
#   ASSUMPTION: the table gives magnitudes; we take them as rising eastbound (increasing chainage),
#   so westbound trains see them falling. The branch is on viaduct/embankment; no track chart found.
# Speed limit: 120 km/h maximum operating speed (Table 5.6); ASSUMPTION: no lower civil limits
#   (no speed-limit chart was found).
# Signalling: ASSUMPTION fixed blocks of at most 1,500 m between stations (no signal plan found).
schema_version: 1
name: Babylon Branch (Jamaica - Seaford), Allen (2022) Table 5.4 segments
source: "Allen (2022) Table 5.4 (lengths in m, gradients)"
tracks: 2                      # double track, one per direction, 750 V DC top-contact third rail
stations:
  - {code: JAM, name: Jamaica, chainage_m: 0.0}
  - {code: SAB, name: St. Albans, chainage_m: 3541.0}
  - {code: VSM, name: Valley Stream, chainage_m: 10058.8}
  - {code: LYN, name: Lynbrook, chainage_m: 10863.5}
  - {code: RVC, name: Rockville Centre, chainage_m: 15570.8}
  - {code: BWN, name: Baldwin, chainage_m: 19030.7}
  - {code: FPT, name: Freeport, chainage_m: 21082.6}
  - {code: MRK, name: Merrick, chainage_m: 23939.2}
  - {code: BMR, name: Bellmore, chainage_m: 25950.9}
  - {code: WGH, name: Wantagh, chainage_m: 27721.1}
  - {code: SFD, name: Seaford, chainage_m: 29853.5}
gradients:                     # grade_permille = Table 5.4 % x 10, segment by segment
  - {start_m: 0.0, grade_permille: 7.00}    # segment 1 JAM-SAB: 0.7 %
  - {start_m: 3541.0, grade_permille: 0.02}    # segment 2 SAB-VSM: 0.002 %
  - {start_m: 10058.8, grade_permille: 3.60}    # segment 3 VSM-LYN: 0.36 %
  - {start_m: 10863.5, grade_permille: 0.30}    # segment 4 LYN-RVC: 0.03 %
  - {start_m: 15570.8, grade_permille: 0.20}    # segment 5 RVC-BWN: 0.02 %
  - {start_m: 19030.7, grade_permille: 1.00}    # segment 6 BWN-FPT: 0.1 %
  - {start_m: 21082.6, grade_permille: 0.80}    # segment 7 FPT-MRK: 0.08 %
  - {start_m: 23939.2, grade_permille: 0.70}    # segment 8 MRK-BMR: 0.07 %
  - {start_m: 25950.9, grade_permille: 1.30}    # segment 9 BMR-WGH: 0.13 %
  - {start_m: 27721.1, grade_permille: 0.14}    # segment 10 WGH-SFD: 0.014 %
speed_limits:
  - {start_m: 0.0, limit_kmh: 120.0}
signalling:
  block_length_m: 1500.0
