"""An independent reference for the DP: the same minimum-energy problem as a direct-collocation
NLP in distance, solved by Ipopt through CasADi (a test extra). Formulation: docs/optimiser.md,
"Independent check".

Nodes s_0 = 0 < ... < s_N = L (equal stages of length h), speeds v_k at the nodes and, per
stage, a constant tractive force F_t, braking force F_b and its electric part F_e:

    m_eff (v_{k+1}^2 - v_k^2) / (2 h) = F_t - F_b - R(v_m) - F_g          (energy per stage, exact
                                                                           for a constant force)
    v_m^2 = (v_k^2 + v_{k+1}^2) / 2,   t_k = 2 h / (v_k + v_{k+1}),   sum t_k <= T
    0 <= F_t <= min(F_max, mu(v_m) W cos theta),   F_t v_m <= eta P       (traction limits)
    0 <= F_b <= mu(v_m) W cos theta,   0 <= F_e <= min(F_b, F_e,max),   F_e v_m eta_r <= P_e,max
    -b_max <= (v_{k+1}^2 - v_k^2) / (2 h) <= a_max,   v_k <= the limit of both adjacent stages
    v_0 = v_N = 0
    minimise  E = sum h (F_t / eta - rec eta_r F_e)                        [J]

F_e is free within its limits: with rec > 0 the optimum takes all the electric brake gives,
which is the kernel's blending rule (electric first, friction for the rest). The stage grade is
the exact elevation change over the stage (as the DP). Not modelled (the test cases avoid them):
curvature, a speed-force curve, the electric brake's minimum speed, wind. Unlike the kernel the
NLP may brake at any rate, so it is a relaxation of what the kernel can drive.

The initial guess is a trapezoid (comfort acceleration, a constant speed, comfort braking) from
the line and train data only: nothing of the DP goes in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from netsim.foundation.units import G_M_PER_S2, J_PER_KWH
from netsim.line import Path
from netsim.vehicle import TrainParams


@dataclass
class NLPResult:
    energy_kwh: float
    time_s: float
    s: np.ndarray
    v: np.ndarray
    status: str
    iterations: int


def solve_nlp(tp: TrainParams, path: Path, running_time_s: float, receptivity: float,
              n_stages: int = 120) -> NLPResult:
    if tp.force_curve is not None or tp.wind_along_m_per_s or any(path.curvature_deg):
        raise ValueError("the NLP reference does not model speed-force curves, wind or curves")
    L = path.length_m
    N = n_stages
    h = L / N
    s = np.linspace(0.0, L, N + 1)
    sin_g = np.array([(path.elevation_m(s[k + 1]) - path.elevation_m(s[k])) / h for k in range(N)])
    cos_g = np.sqrt(1.0 - sin_g ** 2)
    fg = tp.mass_kg * G_M_PER_S2 * sin_g
    # the lowest limit inside each stage (as the DP), capped by the train's top speed
    lim = []
    for k in range(N):
        inside = [v for x, v in zip(path.limit_s, path.limit_m_per_s) if s[k] < x < s[k + 1]]
        lim.append(min([path.limit_at(s[k])] + inside + [tp.max_speed_m_per_s]))
    lim = np.array(lim)
    v_node_max = np.minimum(np.r_[lim, lim[-1]], np.r_[lim[0], lim])
    meff = tp.effective_mass_kg
    W = tp.mass_kg * G_M_PER_S2

    opti = ca.Opti()
    v = opti.variable(N + 1)
    ft = opti.variable(N)
    fb = opti.variable(N)
    fe = opti.variable(N)
    v2 = v * v
    vm = ca.sqrt(0.5 * (v2[:-1] + v2[1:]))
    acc = (v2[1:] - v2[:-1]) / (2.0 * h)
    res = tp.davis_a_n + tp.davis_b * vm + tp.davis_c * vm * vm
    mu = ca.fmax(tp.mu_min, tp.mu0 - tp.mu_slope * vm)
    opti.subject_to(meff * acc == ft - fb - res - fg)
    opti.subject_to(ca.sum1(2.0 * h / (v[:-1] + v[1:])) <= running_time_s)
    opti.subject_to(v[0] == 0)
    opti.subject_to(v[N] == 0)
    opti.subject_to(opti.bounded(0.3, v[1:N], v_node_max[1:N]))
    opti.subject_to(opti.bounded(-tp.max_decel_m_per_s2, acc, tp.max_accel_m_per_s2))
    opti.subject_to(ft >= 0)
    if math.isfinite(tp.max_tractive_force_n):
        opti.subject_to(ft <= tp.max_tractive_force_n)
    opti.subject_to(ft <= mu * W * cos_g)
    opti.subject_to(ft * vm <= tp.traction_efficiency * tp.max_power_w)
    opti.subject_to(fb >= 0)
    opti.subject_to(fb <= mu * W * cos_g)
    regen = receptivity > 0 and tp.regen_max_power_w > 0
    if regen:
        opti.subject_to(fe >= 0)
        opti.subject_to(fe <= fb)
        opti.subject_to(fe <= tp.regen_max_force_n)
        opti.subject_to(fe * vm * tp.regen_efficiency <= tp.regen_max_power_w)
    else:
        opti.subject_to(fe == 0)
    energy = ca.sum1(h * (ft / tp.traction_efficiency - receptivity * tp.regen_efficiency * fe))
    opti.minimize(energy / J_PER_KWH)
    # initial guess: trapezoid at the mean speed x 1.25 (line and train data only)
    v_c = min(1.25 * L / running_time_s, 0.95 * float(np.min(v_node_max[1:N])))
    guess = np.minimum.reduce([np.full(N + 1, v_c), np.sqrt(2 * 0.5 * tp.max_accel_m_per_s2 * s),
                               np.sqrt(2 * 0.5 * tp.max_decel_m_per_s2 * (L - s)), v_node_max])
    guess[1:N] = np.maximum(guess[1:N], 0.5)
    opti.set_initial(v, guess)
    gv2 = guess ** 2
    gacc = (gv2[1:] - gv2[:-1]) / (2 * h)
    gvm = np.sqrt(0.5 * (gv2[:-1] + gv2[1:]))
    gnet = meff * gacc + tp.davis_a_n + tp.davis_b * gvm + tp.davis_c * gvm ** 2 + fg
    opti.set_initial(ft, np.maximum(gnet, 0.0))
    opti.set_initial(fb, np.maximum(-gnet, 0.0))
    opti.set_initial(fe, 0.0)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "max_iter": 500, "tol": 1e-10, "acceptable_tol": 1e-8,
                 "sb": "yes"})
    sol = opti.solve()
    vv = np.asarray(sol.value(v)).ravel()
    t = float(np.sum(2.0 * h / (vv[:-1] + vv[1:])))
    stats = sol.stats()
    return NLPResult(float(sol.value(energy)) / J_PER_KWH, t, s, vv, stats["return_status"],
                     int(stats["iter_count"]))
