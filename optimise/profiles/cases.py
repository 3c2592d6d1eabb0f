"""Seeded random trains and lines for testing the speed-profile optimiser (issue #14).

:func:`random_case` draws one vehicle file and one line file from a seed and validates both
through their schemas (:class:`netsim.vehicle.VehicleFile`, :class:`netsim.line.LineFile`), so
every case is an input a user could give. The ranges cover what users bring beyond the bundled
Babylon cases: commuter and intercity EMUs (60-160 km/h, 5-25 kW/t at the shoe), trains whose
power limit makes cruising below the line speed optimal, regenerative brakes weaker than the
comfort deceleration (or none), sections of 0.8-50 km with speed restrictions anywhere and
grades to +-40 permille.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netsim.line import Line, LineFile, Path
from netsim.vehicle import TrainParams, VehicleFile, train_params


@dataclass(frozen=True)
class Case:
    seed: int
    tp: TrainParams
    path: Path
    vehicle: dict
    line: dict

    def describe(self) -> str:
        tp = self.tp
        return (f"seed {self.seed}: {self.path.length_m / 1000:.1f} km, "
                f"{tp.mass_kg / 1000:.0f} t, {tp.max_power_w / tp.mass_kg:.1f} W/kg, "
                f"v_max {tp.max_speed_m_per_s * 3.6:.0f} km/h, "
                f"regen {tp.regen_max_power_w / 1e6:.1f} MW")


def random_vehicle(rng: np.random.Generator) -> dict:
    """A vehicle file (as a dict) within the schema's domain."""
    cars = int(rng.integers(2, 13))
    car_mass = float(rng.uniform(35e3, 65e3))
    mass = cars * car_mass
    v_max_kmh = float(rng.uniform(60.0, 160.0))
    power_per_kg = float(rng.uniform(5.0, 25.0))      # at the shoe [W/kg]
    veh = {
        "schema_version": 1, "name": "random", "cars": cars, "axles_per_car": 4,
        "car_length_m": float(rng.uniform(18.0, 27.0)), "empty_mass_kg": mass,
        "payload_kg": {"peak": float(rng.uniform(0.05, 0.25)) * mass},
        "rotating_mass_factor": float(rng.uniform(1.03, 1.12)),
        "max_speed_m_per_s": v_max_kmh / 3.6,
        "comfort": {"max_acceleration_m_per_s2": float(rng.uniform(0.5, 1.2)),
                    "max_deceleration_m_per_s2": float(rng.uniform(0.6, 1.4))},
        "traction": {"max_power_w": power_per_kg * mass, "efficiency": float(rng.uniform(0.75, 0.92))},
        "adhesion": {"model": "linear", "mu_at_standstill": float(rng.uniform(0.2, 0.35)),
                     "mu_slope_per_m_per_s": float(rng.uniform(0.0, 0.006)), "mu_min": 0.05},
    }
    if rng.random() < 0.5:
        veh["traction"]["max_force_n"] = float(rng.uniform(0.9, 1.3)) * mass
    if rng.random() < 0.85:
        # an electric brake from a fraction of the traction power; its force limit may lie
        # below the comfort deceleration (friction blends in)
        veh["regenerative_braking"] = {
            "max_power_w": float(rng.uniform(0.3, 1.2)) * power_per_kg * mass,
            "max_force_n": float(rng.uniform(0.3, 1.2)) * mass,
            "min_speed_m_per_s": float(rng.uniform(0.0, 3.0)),
            "efficiency": float(rng.uniform(0.7, 0.9))}
    if rng.random() < 0.5:
        veh["resistance"] = {"model": "modified_davis", "k_aero": float(rng.uniform(0.05, 0.1))}
    else:
        m_t = mass / 1000.0
        veh["resistance"] = {"model": "davis", "a_n": float(rng.uniform(5.0, 15.0)) * m_t,
                             "b_n_per_m_per_s": float(rng.uniform(0.0, 0.3)) * m_t,
                             "c_n_per_m_per_s2": float(rng.uniform(3.0, 12.0)) * cars}
    return veh


def random_line(rng: np.random.Generator, length_m: tuple[float, float] = (800.0, 50000.0)) -> dict:
    """A line file (as a dict) of one section: grades to +-40 permille, 1-4 speed pieces."""
    L = float(np.exp(rng.uniform(np.log(length_m[0]), np.log(length_m[1]))))
    L = round(L, 1)
    n_g = int(rng.integers(1, 6))
    g_starts = np.sort(rng.uniform(0.0, L, n_g - 1)) if n_g > 1 else np.array([])
    gradients = [{"start_m": 0.0, "grade_permille": float(rng.uniform(-40.0, 40.0)) * (rng.random() < 0.8)}]
    gradients += [{"start_m": float(round(x, 1)), "grade_permille": float(rng.uniform(-40.0, 40.0))}
                  for x in g_starts]
    top = float(rng.uniform(60.0, 160.0))
    n_l = int(rng.integers(1, 5))
    l_starts = np.sort(rng.uniform(0.05 * L, 0.95 * L, n_l - 1)) if n_l > 1 else np.array([])
    limits = [{"start_m": 0.0, "limit_kmh": round(top, 1)}]
    limits += [{"start_m": float(round(x, 1)), "limit_kmh": round(float(rng.uniform(40.0, top)), 1)}
               for x in l_starts]
    return {"schema_version": 1, "name": "random line", "tracks": 1,
            "stations": [{"code": "A", "name": "A", "chainage_m": 0.0},
                         {"code": "B", "name": "B", "chainage_m": L}],
            "gradients": _dedupe(gradients), "speed_limits": _dedupe(limits)}


def _dedupe(pieces: list[dict]) -> list[dict]:
    out: list[dict] = []
    for p in pieces:
        if out and p["start_m"] <= out[-1]["start_m"]:
            continue
        out.append(p)
    return out


def random_case(seed: int, length_m: tuple[float, float] = (800.0, 50000.0)) -> Case:
    """One seeded (vehicle, line) pair, both validated by their schemas."""
    rng = np.random.default_rng(seed)
    veh = random_vehicle(rng)
    line = random_line(rng, length_m)
    tp = train_params(VehicleFile.model_validate(veh), "peak")
    path = Line(LineFile.model_validate(line)).path("A", "B")
    return Case(seed, tp, path, veh, line)
