"""The train's force laws: one source for the TPS kernel and the speed-profile optimiser.

Every law comes in two forms side by side with the same name: a scalar form on Python floats
(``math``; used by the time-stepping kernel :mod:`netsim.tps`, whose tick costs a few
microseconds, so no numpy there) and an ``_array`` form on numpy arrays (used by the dynamic
programme :mod:`optimise.profiles.dp`, which evaluates whole speed grids at once). The two are
written with the same operations in the same order, so they agree to rounding;
``tests/netsim/test_physics.py`` checks that for every bundled vehicle on random states.

Conventions (SI throughout): ``v`` speed [m/s] (>= 0); ``grade`` rise over run [-] (tan theta;
a path's ``grade_at``); ``curvature_deg`` degree of curvature D [deg per 100 ft chord];
forces [N], powers [W]. ``tp`` is a :class:`~netsim.vehicle.TrainParams` for one load level.

Laws and their sources (Kim & Chien 2010 = seed ``000_…``; Allen 2022 = seed ``001_…``):

* adhesion  mu(v) = max(mu_min, mu_0 - k v)  (000 Eq. 4, converted from mi/h; 001 listing);
  a constant mu is the case k = 0;
* tractive effort  F_t <= min(eta P / v, mu(v) W cos(theta), F_max, F_curve(v))  (000 Eq. 2-3,
  5; F_max and the speed-force curve are optional vehicle data);
* comfort limit on acceleration  m_eff a <= m_eff a_max, i.e. F_t <= m_eff a_max + R + F_g
  (000 Eq. 8-9, 12; m_eff = rho m);
* running resistance  R = A + B v + C v_r|v_r| + c_D m D  with v_r = v + wind along the track.
  Both resistance models of a vehicle file reduce to this polynomial when
  :func:`netsim.vehicle.train_params` builds ``tp``: a plain Davis triple as given, and the
  modified Davis equation (000 Eq. 6-7; K = 0.07 as 001 Table 5.1) multiplied out and
  converted to SI; its curvature term 0.8 lbf/ton per degree is ``c_D``
  (:data:`netsim.vehicle.CURVATURE_N_PER_KG_DEG`). Its grade term 20 lbf/ton per % is exactly
  m g G/100, which the grade force below carries (the seed's AAR form, 001 Eq. 4.2, is not
  used: its units are inconsistent, see the seeds' README);
* grade force  F_g = m g sin(theta);
* braking: adhesion limit  F_b <= mu(v) W cos(theta)  (000 Eq. 5, 10); the service brake
  decelerates at the comfort rate b_max (000 Eq. 11, 13) unless adhesion cannot give it;
* regenerative (electric) brake: the part of a braking force F_b it takes is
  min(F_b, F_e,max, P_e,max / (eta_r v)) at v >= v_min, else 0; the electrical power returned
  at the shoe is F_e v eta_r (001 Eq. 4.19, regeneration coefficient eta_r). ``regen_cap_w``
  lowers P_e,max (a supply that cannot take more). Its capacity (the most it can give) is
  min(F_e,max, P_e,max / (eta_r v)) at v >= v_min. A vehicle without blended braking
  (``tp.blended_braking`` false) cannot split a demand: the electric brake takes F_b when its
  capacity covers it, otherwise friction takes all of F_b;
* braking laws (issue #13): the service brake at the comfort rate (above), a target rate
  b <= b_max, or the electric brake alone (its capacity, comfort-capped; below v_min, where it
  fades, friction finishes at the comfort rate).
"""

from __future__ import annotations

import math

import numpy as np

from netsim.foundation.units import G_M_PER_S2
from netsim.vehicle import CURVATURE_N_PER_KG_DEG, TrainParams

V_STANDSTILL_M_PER_S = 1e-6     # below this a power limit P / v is not applied (no force bound)

__all__ = [
    "adhesion_mu", "adhesion_mu_array",
    "grade_force_n", "grade_force_n_array",
    "running_resistance_n", "running_resistance_n_array",
    "max_tractive_force_n", "max_tractive_force_n_array",
    "comfort_traction_limit_n",
    "max_braking_force_n", "max_braking_force_n_array",
    "braking_deceleration_m_per_s2", "braking_deceleration_m_per_s2_array",
    "electric_brake_force_n", "electric_brake_force_n_array",
    "electric_brake_capacity_n", "electric_brake_capacity_n_array",
    "SERVICE", "ELECTRIC", "check_braking_law",
]

SERVICE, ELECTRIC = "service", "electric"     # braking laws; a float is a target rate [m/s^2]


def check_braking_law(law) -> str | float:
    """A braking law: ``"service"`` (comfort rate), ``"electric"`` (electric brake only) or
    a target deceleration [m/s^2] > 0. Raises ValueError otherwise."""
    if law in (SERVICE, ELECTRIC):
        return law
    if isinstance(law, (int, float)) and not isinstance(law, bool) and math.isfinite(law) and law > 0:
        return float(law)
    raise ValueError(f"braking must be 'service', 'electric' or a deceleration > 0 in m/s^2, not {law!r}")


# ------------------------------------------------------------------------------- adhesion

def adhesion_mu(tp: TrainParams, v: float) -> float:
    """Coefficient of adhesion mu(v) = max(mu_min, mu_0 - k v) [-] (000 Eq. 4)."""
    return max(tp.mu_min, tp.mu0 - tp.mu_slope * v)


def adhesion_mu_array(tp: TrainParams, v: np.ndarray) -> np.ndarray:
    """Array form of :func:`adhesion_mu` [-]."""
    return np.maximum(tp.mu_min, tp.mu0 - tp.mu_slope * v)


# ---------------------------------------------------------------------------------- grade

def grade_force_n(tp: TrainParams, grade: float) -> float:
    """Grade force m g sin(theta) for a grade tan(theta) = rise/run [N] (000 Eq. 6, 20 G W)."""
    return grade_force_core(tp.mass_kg, grade)


def grade_force_core(mass_kg: float, grade: float) -> float:
    """:func:`grade_force_n` on plain floats [N]."""
    return mass_kg * G_M_PER_S2 * grade / math.sqrt(1.0 + grade * grade)


def grade_force_n_array(tp: TrainParams, grade: np.ndarray) -> np.ndarray:
    """Array form of :func:`grade_force_n` [N]."""
    return tp.mass_kg * G_M_PER_S2 * grade / np.sqrt(1.0 + grade * grade)


# ----------------------------------------------------------------------------- resistance

def running_resistance_n(tp: TrainParams, v: float, curvature_deg: float = 0.0) -> float:
    """Running resistance A + B v + C v_r|v_r| + c_D m D [N], grade excluded
    (000 Eq. 6-7 reduced to a Davis polynomial; v_r = v + wind along the track)."""
    return resistance_core(tp.davis_a_n, tp.davis_b, tp.davis_c, tp.wind_along_m_per_s,
                           CURVATURE_N_PER_KG_DEG * tp.mass_kg, v, curvature_deg)


def resistance_core(a_n: float, b: float, c: float, wind_m_per_s: float, curve_n_per_deg: float,
                    v: float, curvature_deg: float) -> float:
    """:func:`running_resistance_n` on plain floats (Davis A, B, C, wind along the track,
    curvature resistance per degree c_D m [N/deg]) [N]; compiled as is by the kernel
    :mod:`netsim._tps_kernel`."""
    vr = v + wind_m_per_s
    r = a_n + b * v + c * vr * abs(vr)
    if curvature_deg:
        r += curve_n_per_deg * curvature_deg
    return r


def running_resistance_n_array(tp: TrainParams, v: np.ndarray,
                               curvature_deg: float | np.ndarray = 0.0) -> np.ndarray:
    """Array form of :func:`running_resistance_n` [N] (``curvature_deg`` scalar or array)."""
    vr = v + tp.wind_along_m_per_s
    r = tp.davis_a_n + tp.davis_b * v + tp.davis_c * vr * np.abs(vr)
    return r + CURVATURE_N_PER_KG_DEG * tp.mass_kg * np.asarray(curvature_deg)


# ------------------------------------------------------------------------------- traction

def _power_w(tp: TrainParams, power_cap_w: float | None) -> float:
    return tp.max_power_w if power_cap_w is None else min(tp.max_power_w, max(0.0, power_cap_w))


def max_tractive_force_n(tp: TrainParams, v: float, grade: float,
                         power_cap_w: float | None = None) -> float:
    """Highest tractive effort min(eta P / v, mu(v) W cos(theta), F_max, F_curve(v)) [N]
    (000 Eq. 2-3, 5). ``power_cap_w`` [W] lowers P (what the supply can give at the shoe)."""
    f = tractive_core(tp.traction_efficiency, _power_w(tp, power_cap_w), tp.mu_min, tp.mu0, tp.mu_slope,
                      tp.mass_kg, tp.max_tractive_force_n, v, grade)
    if tp.force_curve is not None:
        f = min(f, float(np.interp(v, [q[0] for q in tp.force_curve], [q[1] for q in tp.force_curve])))
    return f


def tractive_core(eta: float, power_w: float, mu_min: float, mu0: float, mu_slope: float, mass_kg: float,
                  max_force_n: float, v: float, grade: float) -> float:
    """:func:`max_tractive_force_n` on plain floats, the speed-force curve excepted:
    min(eta P / v, mu(v) W cos(theta), F_max) for a power P [W] already capped [N]."""
    f = eta * power_w / v if v > V_STANDSTILL_M_PER_S else math.inf
    cos_t = 1.0 / math.sqrt(1.0 + grade * grade)
    return min(f, max(mu_min, mu0 - mu_slope * v) * mass_kg * G_M_PER_S2 * cos_t, max_force_n)


def max_tractive_force_n_array(tp: TrainParams, v: np.ndarray, grade: float | np.ndarray = 0.0,
                               power_cap_w: float | None = None) -> np.ndarray:
    """Array form of :func:`max_tractive_force_n` [N]."""
    p = _power_w(tp, power_cap_w)
    # (the maximum only keeps the unused branch finite: where it is used v > V_STANDSTILL)
    f = np.where(v > V_STANDSTILL_M_PER_S,
                 tp.traction_efficiency * p / np.maximum(v, V_STANDSTILL_M_PER_S), math.inf)
    cos_t = 1.0 / np.sqrt(1.0 + grade * grade)
    f = np.minimum(f, adhesion_mu_array(tp, v) * tp.mass_kg * G_M_PER_S2 * cos_t)
    f = np.minimum(f, tp.max_tractive_force_n)
    if tp.force_curve is not None:
        f = np.minimum(f, np.interp(v, [q[0] for q in tp.force_curve], [q[1] for q in tp.force_curve]))
    return f


def comfort_traction_limit_n(tp: TrainParams, resistance_n, grade_force_n):
    """Tractive force that gives the comfort acceleration a_max: m_eff a_max + R + F_g [N]
    (000 Eq. 8-9 with Eq. 12). Plain arithmetic: works on floats and arrays alike."""
    return comfort_core(tp.mass_kg, tp.rotating_mass_factor, tp.max_accel_m_per_s2, resistance_n, grade_force_n)


def comfort_core(mass_kg, rotating_mass_factor, max_accel_m_per_s2, resistance_n, grade_force_n):
    """:func:`comfort_traction_limit_n` on plain numbers [N]."""
    return mass_kg * rotating_mass_factor * max_accel_m_per_s2 + resistance_n + grade_force_n


# -------------------------------------------------------------------------------- braking

def max_braking_force_n(tp: TrainParams, v: float, grade: float) -> float:
    """Adhesion-limited braking force mu(v) W cos(theta) [N] (000 Eq. 5, 10)."""
    return braking_core(tp.mu_min, tp.mu0, tp.mu_slope, tp.mass_kg, v, grade)


def braking_core(mu_min: float, mu0: float, mu_slope: float, mass_kg: float, v: float, grade: float) -> float:
    """:func:`max_braking_force_n` on plain floats [N]."""
    return max(mu_min, mu0 - mu_slope * v) * mass_kg * G_M_PER_S2 / math.sqrt(1.0 + grade * grade)


def max_braking_force_n_array(tp: TrainParams, v: np.ndarray, grade: float | np.ndarray = 0.0) -> np.ndarray:
    """Array form of :func:`max_braking_force_n` [N]."""
    return adhesion_mu_array(tp, v) * tp.mass_kg * G_M_PER_S2 / np.sqrt(1.0 + grade * grade)


def braking_rate_m_per_s2(tp: TrainParams, law: str | float) -> float:
    """The rate a braking law brakes at where adhesion and the electric brake allow [m/s^2]:
    the comfort rate b_max, or a target rate below it (a float law)."""
    rate = tp.max_decel_m_per_s2
    if law != SERVICE and law != ELECTRIC and law < rate:
        rate = law
    return rate


def braking_deceleration_m_per_s2(tp: TrainParams, v: float, grade: float, passive_n: float,
                                  law: str | float = SERVICE, regen: bool = True) -> float:
    """Deceleration of a braking law [m/s^2]. ``"service"``: the comfort rate b_max (000 Eq.
    11, 13) unless adhesion cannot give it (Eq. 10); a float b: the rate min(b, b_max), so
    limited; ``"electric"``: what the electric brake's capacity gives (comfort- and
    adhesion-capped), and below its minimum speed (or without ``regen``) the comfort rate.
    In every law the passive forces ``passive_n`` = R + F_g [N] alone may exceed the rate
    (then no brake)."""
    rate = braking_rate_m_per_s2(tp, law)
    f_e = (electric_capacity_core(tp.regen_max_power_w, tp.regen_max_power_w, tp.regen_max_force_n,
                                  tp.regen_min_speed_m_per_s, tp.regen_efficiency, v)
           if law == ELECTRIC and regen and tp.regen_max_power_w > 0 and v >= tp.regen_min_speed_m_per_s
           else math.inf)
    return braking_deceleration_core(tp.mass_kg * tp.rotating_mass_factor, rate, passive_n,
                                     max_braking_force_n(tp, v, grade), f_e)


def braking_deceleration_core(meff_kg: float, rate_m_per_s2: float, passive_n: float,
                              adhesion_n: float, electric_n: float) -> float:
    """:func:`braking_deceleration_m_per_s2` on plain floats: the effective mass [kg], the
    law's rate [m/s^2], the passive forces R + F_g [N], the adhesion limit of the brake [N]
    and the electric brake's capacity where the law brakes electrically (inf otherwise) [N]
    [m/s^2]."""
    need = meff_kg * rate_m_per_s2 - passive_n
    if need <= 0:
        return passive_n / meff_kg
    f = min(need, adhesion_n)
    f = min(f, electric_n)
    return (f + passive_n) / meff_kg


def braking_deceleration_m_per_s2_array(tp: TrainParams, v: np.ndarray, grade: float | np.ndarray,
                                        passive_n: np.ndarray, law: str | float = SERVICE,
                                        regen: bool = True) -> np.ndarray:
    """Array form of :func:`braking_deceleration_m_per_s2` [m/s^2]."""
    meff = tp.mass_kg * tp.rotating_mass_factor
    rate = braking_rate_m_per_s2(tp, law)
    need = meff * rate - passive_n
    f = np.minimum(need, max_braking_force_n_array(tp, v, grade))
    if law == ELECTRIC and regen and tp.regen_max_power_w > 0:
        f = np.where(v >= tp.regen_min_speed_m_per_s, np.minimum(f, electric_brake_capacity_n_array(tp, v)), f)
    braked = (f + passive_n) / meff
    return np.where(need <= 0, passive_n / meff, braked)


def electric_brake_capacity_n(tp: TrainParams, v: float, regen_cap_w: float | None = None) -> float:
    """The most braking force the electric brake can give at speed v [N]:
    min(F_e,max, P_e,max / (eta_r v)) at v >= v_min, else 0 (001 Eq. 4.19 limits)."""
    p_el = tp.regen_max_power_w if regen_cap_w is None else min(tp.regen_max_power_w, regen_cap_w)
    return electric_capacity_core(tp.regen_max_power_w, p_el, tp.regen_max_force_n,
                                  tp.regen_min_speed_m_per_s, tp.regen_efficiency, v)


def electric_capacity_core(max_power_w: float, power_w: float, max_force_n: float,
                           min_speed_m_per_s: float, efficiency: float, v: float) -> float:
    """:func:`electric_brake_capacity_n` on plain floats: the vehicle's P_e,max ``max_power_w``
    and the limit that applies ``power_w`` [W] [N]."""
    if max_power_w <= 0 or v < min_speed_m_per_s:
        return 0.0
    f_pow = power_w / (efficiency * v) if v > V_STANDSTILL_M_PER_S else math.inf
    return min(max_force_n, f_pow)


def electric_brake_capacity_n_array(tp: TrainParams, v: np.ndarray,
                                    regen_cap_w: float | None = None) -> np.ndarray:
    """Array form of :func:`electric_brake_capacity_n` [N]."""
    v = np.asarray(v, dtype=float)
    if tp.regen_max_power_w <= 0:
        return np.zeros(v.shape)
    p_el = tp.regen_max_power_w if regen_cap_w is None else min(tp.regen_max_power_w, regen_cap_w)
    f_pow = np.where(v > V_STANDSTILL_M_PER_S,
                     p_el / (tp.regen_efficiency * np.maximum(v, V_STANDSTILL_M_PER_S)), math.inf)
    return np.where(v >= tp.regen_min_speed_m_per_s, np.minimum(tp.regen_max_force_n, f_pow), 0.0)


def electric_brake_force_n(tp: TrainParams, v: float, f_brake: float, regen: bool = True,
                           regen_cap_w: float | None = None) -> float:
    """Part of a braking force ``f_brake`` [N] the regenerative brake takes [N]:
    min(F_b, F_e,max, P_e,max / (eta_r v)) at v >= v_min, else 0 (the rest is friction);
    without blended braking, F_b if the capacity covers it, else 0.
    P_e,max [W] is the vehicle's limit at the shoe, lowered to ``regen_cap_w`` if given; the
    power returned is F_e v eta_r (001 Eq. 4.19)."""
    p_el = tp.regen_max_power_w if regen_cap_w is None else min(tp.regen_max_power_w, regen_cap_w)
    return electric_brake_core(regen, tp.regen_max_power_w, p_el, tp.regen_max_force_n, tp.regen_min_speed_m_per_s,
                               tp.regen_efficiency, tp.blended_braking, v, f_brake)


def electric_brake_core(regen: bool, max_power_w: float, power_w: float, max_force_n: float, min_speed_m_per_s: float,
                        efficiency: float, blended: bool, v: float, f_brake: float) -> float:
    """:func:`electric_brake_force_n` on plain numbers: the vehicle's P_e,max ``max_power_w``,
    the power limit that applies ``power_w`` (P_e,max or lower) [W] [N]."""
    if not regen or max_power_w <= 0 or v < min_speed_m_per_s or f_brake <= 0:
        return 0.0
    f_pow = power_w / (efficiency * v) if v > V_STANDSTILL_M_PER_S else math.inf
    fe = min(f_brake, max_force_n, f_pow)
    if not blended and fe < f_brake:
        return 0.0
    return fe


def electric_brake_force_n_array(tp: TrainParams, v: np.ndarray, f_brake: np.ndarray, regen: bool = True,
                                 regen_cap_w: float | None = None) -> np.ndarray:
    """Array form of :func:`electric_brake_force_n` [N]."""
    f_brake = np.asarray(f_brake, dtype=float)
    if not regen or tp.regen_max_power_w <= 0:
        return np.zeros(np.broadcast(v, f_brake).shape)
    p_el = tp.regen_max_power_w if regen_cap_w is None else min(tp.regen_max_power_w, regen_cap_w)
    f_pow = np.where(v > V_STANDSTILL_M_PER_S,
                     p_el / (tp.regen_efficiency * np.maximum(v, V_STANDSTILL_M_PER_S)), math.inf)
    fe = np.minimum(np.minimum(f_brake, tp.regen_max_force_n), f_pow)
    if not tp.blended_braking:
        fe = np.where(fe < f_brake, 0.0, fe)
    return np.where((v >= tp.regen_min_speed_m_per_s) & (f_brake > 0), fe, 0.0)
