# Jamaica - East New York (LIRR Atlantic Branch / Hempstead service), case study 1 of Allen (2022).
# Gradient profile: the forward (acceleration) part of the dissertation's Appendix listing, in ft and %,
# converted to m and permille. Known defects of that listing (documented, not reproduced):
#  - its backward (braking) copy of the profile is not the exact mirror of the forward one (e.g. it
#    has 0.6 % where the forward part has 0.3 %, and -0.75 % without the sign flip); we use the forward one;
#  - one boundary is typed 12432.7 ft where the previous piece ends at 12532.7 ft: we use 12532.7;
#  - the 0.37 % piece is assigned to a misspelt variable in the listing; we take 0.37 % as intended.
# The listing's stations are 26,770 ft (8,159.5 m) apart ("approximately 8 km", section 5.1).
# Speed limit 120 km/h (note of Table 5.3).
schema_version: 1
name: Jamaica - East New York (Allen 2022 case study 1)
source: "Allen (2022) Appendix listing gradient profile; Table 5.3 note"
tracks: 2
stations:
  - {code: JAM, name: Jamaica, chainage_m: 0.0}
  - {code: ENY, name: East New York, chainage_m: 8159.50}
gradients:
  - {start_m: 0.00, grade_permille: 0.0}      # from 0 ft: 0 %
  - {start_m: 56.85, grade_permille: 5.0}     # from 186.5 ft: 0.5 %
  - {start_m: 113.04, grade_permille: 29.0}   # from 370.87 ft: 2.9 %
  - {start_m: 457.90, grade_permille: 2.0}    # from 1502.3 ft: 0.2 %
  - {start_m: 1664.82, grade_permille: 5.8}   # from 5462.0 ft: 0.58 %
  - {start_m: 2498.23, grade_permille: -7.5}  # from 8196.3 ft: -0.75 %
  - {start_m: 3042.94, grade_permille: 8.0}   # from 9983.4 ft: 0.8 %
  - {start_m: 3245.42, grade_permille: -2.7}  # from 10647.7 ft: -0.27 %
  - {start_m: 3819.97, grade_permille: -1.6}  # from 12532.7 ft: -0.16 %
  - {start_m: 5314.61, grade_permille: 2.0}   # from 17436.4 ft: 0.2 %
  - {start_m: 5889.30, grade_permille: 3.7}   # from 19321.84 ft: 0.37 %
  - {start_m: 6464.06, grade_permille: -6.5}  # from 21207.55 ft: -0.65 %
  - {start_m: 7038.83, grade_permille: 3.0}   # from 23093.26 ft: 0.3 %
  - {start_m: 7354.95, grade_permille: 10.0}  # from 24130.4 ft: 1.0 %
  - {start_m: 7700.35, grade_permille: -5.0}  # from 25263.6 ft: -0.5 %
speed_limits:
  - {start_m: 0.0, limit_kmh: 120.0}
