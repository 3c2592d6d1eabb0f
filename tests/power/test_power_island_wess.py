"""An island (every rectifier blocked) where a braking train feeds WESS near their limits.

One train braking 7.30 MW at Jamaica (chainage 29 m, track 1), three WESS of a MILP design,
states of charge 0.845 / 0.194 / 0.900. At 90 % of that braking power both backends find the
operating point: the train clamped at 900 V, the Jamaica WESS at its 5.77 MW limit, Lynbrook
charging 164 kW at its 860 V threshold. More offered power changes nothing but the clamped
train's spill, yet from the cold island start both backends left the Lynbrook WESS at its
charge limit (state 4) at ~1076 V and cycled (891 iterations); the code of c3477ee did too.
It surfaced when the DP's electric-braking plans (issue #13) made such braking at Jamaica
common, and a what-if re-simulation reported the failure instead of a figure. Now a failed
cold solve is tried again with the braking trains offering less (``Network._solve_spilling``):
a solution with every braking train clamped is the original snapshot's solution too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from netsim.coupling import NetworkSupply
from netsim.foundation.errors import ConvergenceError
from netsim.foundation.paths import resolve_data_file
from netsim.line import load_line
from power import check_invariants

DESIGN = Path(__file__).parent / "data" / "island_wess_design.yaml"
SOC = np.array([0.8453449723932023, 0.19436679857815697, 0.9])


def solve(backend: str, scale: float):
    line = load_line(resolve_data_file("babylon", "lines"))
    net = NetworkSupply.from_files(None, str(DESIGN), line).net
    net.backend = backend
    return net.solve(np.array([1]), np.array([28.553560530059258]), np.array([-7298300.889635533 * scale]),
                     state=SOC, dt_s=1.0, rating_w=np.array([8204419.0]), max_current_a=np.array([11000.0]),
                     cutout_v=np.array([500.0]))


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_same_island_at_90_percent_of_the_braking_power_solves(backend):
    snap = solve(backend, 0.9)
    assert snap.voltage_v.max() == pytest.approx(900.0, abs=0.05)        # the train clamped


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_island_with_a_wess_at_its_limit_converges_to_the_clamped_point(backend):
    full, part = solve(backend, 1.0), solve(backend, 0.9)
    # the same operating point: the train clamped at 900 V spills the rest of its offer
    assert full.state[0] == 1
    np.testing.assert_allclose(full.voltage_v, part.voltage_v, atol=1e-9)
    np.testing.assert_allclose(full.current_a, part.current_a, atol=1e-9)
    # booked against the full offer: what it could not inject is burnt
    assert full.regen_offered_w == pytest.approx(7298300.889635533, rel=1e-12)
    assert full.regen_burnt_w == pytest.approx(part.regen_burnt_w + 0.1 * 7298300.889635533,
                                               rel=1e-9)
    assert full.regen_accepted_w == pytest.approx(part.regen_accepted_w, rel=1e-12)
    check_invariants(full).assert_ok(1e-6)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_failed_solve_without_braking_trains_still_fails(backend, monkeypatch):
    """The retry only lowers braking trains' offers: a failed snapshot without one keeps its
    error (here: the solver allowed no iterations)."""
    line = load_line(resolve_data_file("babylon", "lines"))
    net = NetworkSupply.from_files(None, None, line).net
    net.backend = backend
    monkeypatch.setattr(net, "max_iter", 0)
    with pytest.raises(ConvergenceError):
        net.solve(np.array([0]), np.array([5000.0]), np.array([4e6]), rating_w=np.array([8e6]))
