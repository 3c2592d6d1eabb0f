"""Unit conversions used at the edges (published US-unit formulas are converted once)."""

G_M_PER_S2 = 9.80665            # standard gravity [m/s^2]
LBF_N = 4.4482216152605         # 1 lbf [N]
SHORT_TON_KG = 907.18474        # 1 short ton [kg]
MPH_M_PER_S = 0.44704           # 1 mi/h [m/s]
FT_M = 0.3048                   # 1 ft [m]
MILE_M = 1609.344               # 1 mi [m]
HP_W = 745.69987158227          # 1 mechanical hp [W]
KMH_M_PER_S = 1.0 / 3.6         # 1 km/h [m/s]
J_PER_KWH = 3.6e6               # 1 kWh [J]
LB_KG = 0.45359237              # 1 lb (mass) [kg]
