"""WESS designs of the coupled runs that made the solver fail, and a fast stress run
(both backends): several stores near the stations, braking and motoring trains around
them, islands whose surplus is about what a store can take."""

from __future__ import annotations

import numpy as np
import pytest

from tests.power.conftest import babylon_recorded
from power import WessConfig, build_network, with_wess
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
    net = build_network(with_wess(babylon_recorded(), _three()),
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


STATIONS_M = [4506.2, 11426.3, 14001.3, 16576.2, 19794.9, 21887.1, 24623.0, 26393.2,
              28163.5, 30074.7]


def _stores(offset_m, energy_kwh, power_kw, count):
    """``count`` stores ``offset_m`` from the platforms (St. Albans eastwards)."""
    return [WessConfig(name=f"S{k}", chainage_m=x + offset_m if x < 30000 else x,
                       energy_kwh=energy_kwh, power_kw=power_kw, charge_efficiency=0.95,
                       discharge_efficiency=0.95, soc_min=0.1, soc_max=0.9, soc_initial=0.5,
                       charge_threshold_v=860.0, discharge_threshold_v=780.0)
            for k, x in enumerate(STATIONS_M[:count])]


# coupled weekdays that failed before (captured snapshots, values written out)
WEEKDAY_CASES = {
    # ten 15 kWh / 1.5 MW stores 20 m east of the platforms, weekday 26307 s:
    # "did not converge in 290 iterations" (a motoring train, residual 3e-10 V: the
    # island's KCL cycling)
    "ten_stores_26307_s": (
        (20.0, 15.0, 1500.0, 10), [1, 1, 0, 1],
        [9267.722893700986, 16578.639234160288, 16450.410925365697, 24623.0],
        [300000.0, -2298034.3165141493, 300000.0, 300000.0],
        [0.2047187454511821, 0.1, 0.3108868805798779, 0.5486111111111113,
         0.28252626333837294, 0.1726062869294401, 0.40812459246043614,
         0.36754222244872514, 0.1212795893835384, 0.11839777143274365]),
    # five 40 kWh / 3 MW stores 20 m west of the platforms, weekday 32195 s:
    # "rectifier states not settled in 40 passes; substation 'Jamaica'"
    "five_stores_32195_s": (
        (-20.0, 40.0, 3000.0, 5), [1, 0, 1],
        [9009.995644380902, 16570.748764169562, 21887.1],
        [300000.0, -3320080.907297969, 300000.0],
        [0.1908347588862345, 0.1, 0.14989682318227068, 0.2971204261973672,
         0.2380469916941809]),
}


@pytest.mark.parametrize("case", sorted(WEEKDAY_CASES))
def test_weekday_snapshots_of_other_designs(backend, case):
    (off, e, pk, count), track, x, p, soc = WEEKDAY_CASES[case]
    net = build_network(with_wess(babylon_recorded(),
                                  _stores(off, e, pk, count)), backend=backend)
    soc = np.array(soc)
    res = net.solve(np.array(track), np.array(x), np.array(p), soc, 1.0,
                    rating_w=np.full(len(p), 8204419.0))
    stress.check(net, res, soc, 1.0)
    # an island: the store beside the braking train (Rockville Centre) takes the surplus
    # below its limit at its threshold, the others idle, nothing is burnt
    assert not res.substation_conducting.any()
    charging = np.flatnonzero(res.wess_power_w > 1e-3)
    assert charging.tolist() == [3]
    assert 0.5 * -min(p) < res.wess_power_w[3] < pk * 1e3 - 1.0
    assert res.wess_voltage_v[3] == pytest.approx(860.0, abs=0.01)
    assert res.burnt_w.max() < 1e-3
    assert res.regen_accepted_w == pytest.approx(-min(p), rel=1e-9)
