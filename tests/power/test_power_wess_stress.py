"""WESS designs of the coupled runs that made the solver fail, and a fast stress run
(both backends): several stores near the stations, braking and motoring trains around
them, islands whose surplus is about what a store can take."""

from __future__ import annotations

import numpy as np
import pytest

from power import WessConfig, build_network, load_network, with_wess
from tests.power import stress


def _three():
    """three.yaml of the failing weekday: stores at Lynbrook, Rockville Centre, Baldwin."""
    sites = [("LYN", 14001.3, 14.3, 1741.0), ("RVC", 16576.2, 31.3, 2968.0),
             ("BWN", 19794.9, 14.8, 1596.0)]
    return [WessConfig(name=n, chainage_m=x, energy_kwh=e, power_kw=p,
                       charge_efficiency=0.95, discharge_efficiency=0.95, soc_min=0.1,
                       soc_max=0.9, soc_initial=0.5, charge_threshold_v=860.0,
                       discharge_threshold_v=780.0) for n, x, e, p in sites]


def test_weekday_22585_s_three_stores_island_at_a_store_limit(backend):
    """The coupled weekday's failure (ConvergenceError, RVC in state 4, residual -112 V
    after 702 iterations): 3.58 MW of regeneration 6.4 m from Rockville Centre's 2968 kW
    store, 0.6 MW of traction elsewhere.  Every rectifier blocks; the surplus left after
    the store's limit (12 kW) is less than the line losses, so the store charges just below
    its limit at its threshold and the other stores stay idle (no train burns anything)."""
    net = build_network(with_wess(load_network("data/networks/babylon.yaml"), _three()),
                        backend=backend)
    soc = np.array([0.26680195697735093, 0.3690965319872067, 0.314009055562819])
    res = net.solve(np.array([1, 0, 1]),
                    np.array([14497.540055439262, 16569.79388746638, 25593.538575706614]),
                    np.array([300000.0, -3579553.776016921, 300000.0]), soc, 1.0,
                    rating_w=np.full(3, 8204419.0))
    stress.check(net, res, soc, 1.0)
    assert not res.substation_conducting.any()                  # an island
    pw = res.wess_power_w
    assert 2.95e6 < pw[1] < 2968e3 - 1.0                        # below its limit ...
    assert res.wess_voltage_v[1] == pytest.approx(860.0, abs=0.01)   # ... at its threshold
    assert abs(pw[0]) < 1e-3 and abs(pw[2]) < 1e-3
    assert res.wess_voltage_v[0] < 860.0 and res.wess_voltage_v[2] < 860.0
    assert res.burnt_w.max() < 1e-3 and not res.regen_clamped.any()
    assert res.iterations < 40


def test_stress_few_hundred_snapshots_both_backends():
    """360 snapshots x 2 backends of tests/power/stress.py (half of them islands near a
    store's limit): every one converges, obeys Kirchhoff and every element law, and the
    backends agree."""
    fails, its = stress.run(n_designs=12, per_design=30, seed=7, verbose=False)
    assert not fails, fails[0][2:]
    assert its > 0
