import math
from dataclasses import replace

import pytest

from netsim.line import Line, LineFile
from netsim.vehicle import TrainParams, load_vehicle, train_params


@pytest.fixture(scope="session")
def m7():
    return train_params(load_vehicle("data/vehicles/m7_10car.yaml"), "peak")


@pytest.fixture(scope="session")
def kc6():
    return train_params(load_vehicle("data/vehicles/kim_chien_6car.yaml"), "peak")


def _ideal_train(**kw) -> TrainParams:
    """Power and adhesion unlimited, no resistance, constant comfort rates."""
    base = TrainParams(
        name="ideal", load="test", mass_kg=1.0e5, rotating_mass_factor=1.1, length_m=100.0,
        max_speed_m_per_s=40.0, max_accel_m_per_s2=1.0, max_decel_m_per_s2=1.2,
        max_power_w=1e15, traction_efficiency=0.9, max_tractive_force_n=math.inf, force_curve=None,
        regen_max_power_w=0.0, regen_max_force_n=0.0, regen_min_speed_m_per_s=math.inf,
        regen_efficiency=0.0, mu0=10.0, mu_slope=0.0, mu_min=10.0,
        davis_a_n=0.0, davis_b=0.0, davis_c=0.0, wind_along_m_per_s=0.0, auxiliary_power_w=0.0)
    return replace(base, **kw)


def _make_line(length_m: float, grades: list[tuple[float, float]], limit_kmh: float = 200.0) -> Line:
    """A two-station line A-B with piecewise grades [(start_m, permille)]."""
    spec = LineFile.model_validate({
        "schema_version": 1, "name": "test", "tracks": 1,
        "stations": [{"code": "A", "name": "A", "chainage_m": 0.0},
                     {"code": "B", "name": "B", "chainage_m": length_m}],
        "gradients": [{"start_m": s, "grade_permille": g} for s, g in grades],
        "speed_limits": [{"start_m": 0.0, "limit_kmh": limit_kmh}],
    })
    return Line(spec)


@pytest.fixture
def ideal_train():
    return _ideal_train


@pytest.fixture
def make_line():
    return _make_line
