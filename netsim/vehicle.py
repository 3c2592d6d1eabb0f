"""Rolling stock: the vehicle file schema and the SI parameters the TPS kernel uses.

A vehicle file (``data/vehicles/*.yaml``) describes one train formation. The kernel
never sees the file: it gets a :class:`TrainParams` for one load level, with the
resistance reduced to ``A + B v + C v_r|v_r|`` [N] plus grade and curvature terms.

Modified Davis (Kim & Chien 2010, ``000_…`` Eq. 6-7), in US units, per train::

    R [lbf] = N n w (0.6 + 20/w + 0.01 V + K V^2/(w n)) + 20 G W_t + 0.8 D W_t

with N cars, n axles per car, w short tons per axle, V [mph], G grade [%], D degree of
curvature, W_t train weight [short tons]. Multiplied out, the speed terms are a Davis
polynomial: A = N n (0.6 w + 20) lbf, B = 0.01 N n w lbf/mph, C = K N lbf/mph^2, which
:func:`modified_davis_coefficients` converts to SI once. The grade term (20 lbf/ton per
%) is exactly ``m g G/100``, so the kernel uses ``m g sin(theta)``; the curvature term
0.8 lbf/ton per degree is kept for both resistance models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import Field, PositiveFloat, PositiveInt, model_validator

from netsim.foundation.errors import InputError
from netsim.foundation.schema import Strict, load_model
from netsim.foundation.units import LBF_N, MPH_M_PER_S, SHORT_TON_KG

NonNegFloat = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(gt=0, le=1)]

# 0.8 lbf per short ton per degree of curvature (000 Eq. 6) -> N per kg per degree
CURVATURE_N_PER_KG_DEG = 0.8 * LBF_N / SHORT_TON_KG
# degree of curvature D (100-ft chord definition) of a curve of radius R [m]: D = 1746.38 / R
DEG_CURVE_TIMES_RADIUS_M = 5729.578 * 0.3048


class ForcePoint(Strict):
    speed_m_per_s: NonNegFloat
    force_n: NonNegFloat


class Traction(Strict):
    max_power_w: PositiveFloat = Field(
        description="rated power of the traction chain [W]; at the wheel: efficiency x max_power_w (000 Eq. 3)")
    efficiency: Fraction = Field(description="transmission efficiency, wheel power / power at the shoe")
    max_force_n: PositiveFloat | None = None
    force_curve: list[ForcePoint] | None = Field(
        default=None, description="maximum tractive effort vs speed, linear between points")

    @model_validator(mode="after")
    def _curve_sorted(self):
        if self.force_curve is not None:
            sp = [p.speed_m_per_s for p in self.force_curve]
            if len(sp) < 2 or any(b <= a for a, b in zip(sp, sp[1:])):
                raise ValueError("force_curve needs at least two points with increasing speed_m_per_s")
        return self


class RegenerativeBraking(Strict):
    max_power_w: PositiveFloat = Field(description="maximum regenerated electrical power at the shoe [W]")
    max_force_n: PositiveFloat
    min_speed_m_per_s: NonNegFloat = Field(description="below this speed only friction brakes act")
    efficiency: Fraction = Field(description="electrical power returned / mechanical braking power (001 eta_r)")


class Braking(Strict):
    blended: bool = Field(
        True, description="true: the brake controller blends the electric and the friction brake, "
        "electric first, friction makes up the rest of the demanded rate; false: the electric brake "
        "acts alone when it can give the whole demand, otherwise the friction brake takes all of it")


class LinearAdhesion(Strict):
    model: Literal["linear"]
    mu_at_standstill: Fraction
    mu_slope_per_m_per_s: NonNegFloat = Field(description="mu(v) = mu_at_standstill - slope v")
    mu_min: NonNegFloat = 0.05


class ConstantAdhesion(Strict):
    model: Literal["constant"]
    mu: Fraction


class DavisResistance(Strict):
    model: Literal["davis"]
    a_n: NonNegFloat
    b_n_per_m_per_s: NonNegFloat
    c_n_per_m_per_s2: NonNegFloat


class ModifiedDavisResistance(Strict):
    model: Literal["modified_davis"]
    k_aero: NonNegFloat = Field(description="K of 000 Eq. 6 (0.07 conventional equipment)")
    wind_speed_m_per_s: NonNegFloat = 0.0
    wind_angle_deg: float = Field(0.0, description="angle between wind and train direction; 0 = head wind")


class Comfort(Strict):
    max_acceleration_m_per_s2: PositiveFloat
    max_deceleration_m_per_s2: PositiveFloat


class VehicleFile(Strict):
    schema_version: Literal[1]
    name: str
    source: str = ""
    cars: PositiveInt
    axles_per_car: PositiveInt
    car_length_m: PositiveFloat
    empty_mass_kg: PositiveFloat = Field(description="whole train, empty")
    payload_kg: dict[str, NonNegFloat] = Field(description="payload per load level, e.g. peak, offpeak")
    rotating_mass_factor: Annotated[float, Field(ge=1.0, le=1.5)]
    max_speed_m_per_s: PositiveFloat
    comfort: Comfort
    traction: Traction
    regenerative_braking: RegenerativeBraking | None = None
    braking: Braking = Field(default_factory=Braking)
    adhesion: Annotated[Union[LinearAdhesion, ConstantAdhesion], Field(discriminator="model")]
    resistance: Annotated[Union[DavisResistance, ModifiedDavisResistance], Field(discriminator="model")]
    auxiliary_power_w: NonNegFloat = 0.0
    # the train's electrical limits at the shoe (power/ applies them in the network solve)
    max_line_current_a: PositiveFloat | None = Field(
        default=None, description="line-current limit [A]: traction power <= I_max x line voltage")
    low_voltage_cutout_v: PositiveFloat | None = Field(
        default=None, description="line voltage [V] at which traction power reaches zero "
                                  "(default: the network's min_voltage_v)")

    @model_validator(mode="after")
    def _loads(self):
        if not self.payload_kg:
            raise ValueError("payload_kg needs at least one load level (e.g. peak: 0)")
        return self

    @property
    def length_m(self) -> float:
        return self.cars * self.car_length_m


@dataclass(frozen=True)
class TrainParams:
    """Everything the kernel needs about one train at one load level, in SI."""

    name: str
    load: str
    mass_kg: float
    rotating_mass_factor: float
    length_m: float
    max_speed_m_per_s: float
    max_accel_m_per_s2: float
    max_decel_m_per_s2: float
    # traction
    max_power_w: float
    traction_efficiency: float
    max_tractive_force_n: float            # inf if none
    force_curve: tuple[tuple[float, float], ...] | None
    # regeneration (max_power_w 0 -> no regenerative brake)
    regen_max_power_w: float
    regen_max_force_n: float
    regen_min_speed_m_per_s: float
    regen_efficiency: float
    # adhesion mu(v) = max(mu_min, mu0 - slope v)
    mu0: float
    mu_slope: float
    mu_min: float
    # resistance R = a + b v + c v_r |v_r|, v_r = v + wind_along; + curvature per kg per degree
    davis_a_n: float
    davis_b: float
    davis_c: float
    wind_along_m_per_s: float
    auxiliary_power_w: float
    # braking: electric and friction blended (electric first) or not (see Braking)
    blended_braking: bool = True
    max_line_current_a: float = math.inf       # line-current limit [A] (inf: none)
    low_voltage_cutout_v: float = math.nan     # traction zero at this voltage [V] (nan: network's)

    @property
    def effective_mass_kg(self) -> float:
        return self.mass_kg * self.rotating_mass_factor

    def resistance_n(self, v: float) -> float:
        vr = v + self.wind_along_m_per_s
        return self.davis_a_n + self.davis_b * v + self.davis_c * vr * abs(vr)

    def adhesion_mu(self, v: float) -> float:
        return max(self.mu_min, self.mu0 - self.mu_slope * v)


def modified_davis_coefficients(cars: int, axles_per_car: int, mass_kg: float,
                                k_aero: float) -> tuple[float, float, float]:
    """Davis A [N], B [N/(m/s)], C [N/(m/s)^2] of the modified Davis equation (000 Eq. 6-7)."""
    n_axles = cars * axles_per_car
    w_ton = mass_kg / n_axles / SHORT_TON_KG           # weight per axle [short ton]
    a_lbf = n_axles * (0.6 * w_ton + 20.0)
    b_lbf_per_mph = 0.01 * n_axles * w_ton
    c_lbf_per_mph2 = k_aero * cars
    return (a_lbf * LBF_N, b_lbf_per_mph * LBF_N / MPH_M_PER_S,
            c_lbf_per_mph2 * LBF_N / MPH_M_PER_S ** 2)


def load_vehicle(path: str | Path) -> VehicleFile:
    return load_model(path, VehicleFile)


def train_params(veh: VehicleFile, load: str = "peak", *, file: str | Path | None = None,
                 where: str = "--load") -> TrainParams:
    """The kernel's parameters of ``veh`` at a load level; ``where`` names the place the load
    level came from in an error (the option, or a timetable's row)."""
    if load not in veh.payload_kg:
        raise InputError(f"unknown load level '{load}'; the vehicle has {sorted(veh.payload_kg)}",
                         file=file, where=where)
    mass = veh.empty_mass_kg + veh.payload_kg[load]
    res = veh.resistance
    if isinstance(res, DavisResistance):
        a, b, c, wind = res.a_n, res.b_n_per_m_per_s, res.c_n_per_m_per_s2, 0.0
    else:
        a, b, c = modified_davis_coefficients(veh.cars, veh.axles_per_car, mass, res.k_aero)
        wind = math.cos(math.radians(res.wind_angle_deg)) * res.wind_speed_m_per_s
    adh = veh.adhesion
    if isinstance(adh, LinearAdhesion):
        mu0, slope, mu_min = adh.mu_at_standstill, adh.mu_slope_per_m_per_s, adh.mu_min
    else:
        mu0, slope, mu_min = adh.mu, 0.0, adh.mu
    rb = veh.regenerative_braking
    tr = veh.traction
    return TrainParams(
        name=veh.name, load=load, mass_kg=mass, rotating_mass_factor=veh.rotating_mass_factor,
        length_m=veh.length_m, max_speed_m_per_s=veh.max_speed_m_per_s,
        max_accel_m_per_s2=veh.comfort.max_acceleration_m_per_s2,
        max_decel_m_per_s2=veh.comfort.max_deceleration_m_per_s2,
        max_power_w=tr.max_power_w, traction_efficiency=tr.efficiency,
        max_tractive_force_n=tr.max_force_n if tr.max_force_n else math.inf,
        force_curve=tuple((p.speed_m_per_s, p.force_n) for p in tr.force_curve) if tr.force_curve else None,
        regen_max_power_w=rb.max_power_w if rb else 0.0,
        regen_max_force_n=rb.max_force_n if rb else 0.0,
        regen_min_speed_m_per_s=rb.min_speed_m_per_s if rb else math.inf,
        regen_efficiency=rb.efficiency if rb else 0.0,
        mu0=mu0, mu_slope=slope, mu_min=mu_min,
        davis_a_n=a, davis_b=b, davis_c=c, wind_along_m_per_s=wind,
        auxiliary_power_w=veh.auxiliary_power_w,
        blended_braking=veh.braking.blended,
        max_line_current_a=veh.max_line_current_a or math.inf,
        low_voltage_cutout_v=veh.low_voltage_cutout_v or math.nan,
    )
