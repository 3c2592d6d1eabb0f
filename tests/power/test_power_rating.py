"""Current limiting is the train's: below the current-limit voltage a train gets
min(request, rating x f(V)), f falling linearly from 1 at current_limit_start_v to 0 at
min_voltage_v. A train asking for less than its limited power gets all of it."""

import numpy as np
import pytest

from power import build_network
from tests.power.conftest import make_cfg



def _net(backend):
    # one weak substation: a big train sags the voltage into the current-limit band
    return build_network(make_cfg([(0.0, 800.0, 0.03, False)], line=(0.0, 8000.0)), backend=backend)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_part_load_request_is_not_curtailed_in_the_band(backend):
    net = _net(backend)
    x, tr = np.array([4800.0]), np.array([0])
    full = net.solve(tr, x, np.array([4.0e6]))                 # rating = request (default)
    v = float(full.train_voltage_v[0])
    assert 500.0 < v < 600.0                                    # in the band: curtailed
    f = (v - 500.0) / 100.0
    assert full.granted_power_w[0] == pytest.approx(4.0e6 * f, rel=1e-6)
    # the same train (rating 4 MW) asking for 1 MW: its limit rating x f(V) is above 1 MW
    part = net.solve(tr, x, np.array([1.0e6]), rating_w=np.array([4.0e6]))
    vp = float(part.train_voltage_v[0])
    assert 500.0 < vp < 600.0 and 4.0e6 * (vp - 500.0) / 100.0 > 1.0e6   # in the band, not limited
    assert part.granted_power_w[0] == pytest.approx(1.0e6, rel=1e-9)
    assert part.curtailed_w[0] == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_limited_train_gets_rating_times_f(backend):
    net = _net(backend)
    x, tr = np.array([6000.0]), np.array([0])
    s = net.solve(tr, x, np.array([3.0e6]), rating_w=np.array([6.0e6]))
    v = float(s.train_voltage_v[0])
    f = min(max((v - 500.0) / 100.0, 0.0), 1.0)
    assert s.granted_power_w[0] == pytest.approx(min(3.0e6, 6.0e6 * f), rel=1e-6)


def test_backends_agree_with_ratings():
    a, b = _net("numba"), _net("numpy")
    x, tr = np.array([1500.0, 6000.0, 7000.0]), np.array([0, 0, 0])
    p, r = np.array([2.0e6, 3.0e6, -1.0e6]), np.array([5.0e6, 4.0e6, 0.0])
    sa, sb = a.solve(tr, x, p, rating_w=r), b.solve(tr, x, p, rating_w=r)
    assert np.allclose(sa.train_voltage_v, sb.train_voltage_v, atol=1e-7)
