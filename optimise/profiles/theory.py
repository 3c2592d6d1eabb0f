"""Closed-form checks of optimal train control used by the tests and docs.

Albrecht, Howlett, Pudney, Vu & Zhou (2016), "The key principles of optimal train control,
Part 1/2", Transp. Res. B 94: on a level track the energy-optimal journey is maximum power,
speed hold at V, coast, maximum braking; the coast-to-brake speed U satisfies

    phi(V) + phi'(V) (U - V) = rho phi(U),   phi(v) = v r(v)

with r(v) the resistance (force here, the same on both sides) and rho in [0, 1) the value of
regenerated energy relative to traction energy: traction efficiency x regeneration efficiency x
receptivity. With rho = 0: U = V^2 r'(V) / (r(V) + V r'(V)).

Also a synthetic level line and a Davis-resistance train for such checks.
"""

from __future__ import annotations

from scipy.optimize import brentq

from netsim.line import Line, LineFile
from netsim.physics import running_resistance_n
from netsim.vehicle import TrainParams


def _r(tp: TrainParams, v: float) -> float:
    return running_resistance_n(tp, v)        # A + B v + C v^2 for v >= 0 and no wind


def _dr(tp: TrainParams, v: float) -> float:
    return tp.davis_b + 2.0 * tp.davis_c * v


def rho_of(tp: TrainParams, receptivity: float) -> float:
    return tp.traction_efficiency * tp.regen_efficiency * receptivity


def coast_brake_speed(tp: TrainParams, hold_speed_m_per_s: float, rho: float) -> float:
    """U solving phi(V) + phi'(V)(U - V) = rho phi(U) on (0, V) [m/s] (Davis r(v), no wind)."""
    V = hold_speed_m_per_s
    phi = lambda v: v * _r(tp, v)                       # noqa: E731
    dphi = lambda v: _r(tp, v) + v * _dr(tp, v)         # noqa: E731
    return brentq(lambda u: phi(V) + dphi(V) * (u - V) - rho * phi(u), 1e-6, V)


def coast_brake_speed_no_regen(tp: TrainParams, hold_speed_m_per_s: float) -> float:
    """rho = 0: U = V^2 r'(V) / (r(V) + V r'(V))."""
    V = hold_speed_m_per_s
    return V * V * _dr(tp, V) / (_r(tp, V) + V * _dr(tp, V))


def flat_line(length_m: float = 12000.0, limit_kmh: float = 150.0) -> Line:
    """A level line A - B with one speed limit."""
    return Line(LineFile.model_validate({
        "schema_version": 1, "name": f"synthetic level {length_m:g} m", "source": "synthetic",
        "stations": [{"code": "A", "name": "A", "chainage_m": 0.0},
                     {"code": "B", "name": "B", "chainage_m": float(length_m)}],
        "gradients": [{"start_m": 0.0, "grade_permille": 0.0}],
        "speed_limits": [{"start_m": 0.0, "limit_kmh": float(limit_kmh)}]}))


def davis_train(**over) -> TrainParams:
    """A synthetic 400 t EMU with Davis resistance and regenerative limits that do not bind."""
    base = dict(name="synthetic Davis EMU", load="peak", mass_kg=400000.0, rotating_mass_factor=1.05,
                length_m=200.0, max_speed_m_per_s=40.0, max_accel_m_per_s2=1.0, max_decel_m_per_s2=1.0,
                max_power_w=4.0e6, traction_efficiency=0.85, max_tractive_force_n=400e3, force_curve=None,
                regen_max_power_w=1e9, regen_max_force_n=1e9, regen_min_speed_m_per_s=0.0,
                regen_efficiency=0.8, mu0=0.5, mu_slope=0.0, mu_min=0.5, davis_a_n=6000.0, davis_b=100.0,
                davis_c=12.0, wind_along_m_per_s=0.0, auxiliary_power_w=0.0)
    base.update(over)
    return TrainParams(**base)
