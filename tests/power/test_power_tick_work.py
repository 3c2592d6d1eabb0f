"""The per-tick fast path (Network.solve(out=TickWork), power._kernel.tick_solve/tick_finish):
the same numbers as the Snapshot path, bit for bit -- solution, ledger terms, WESS state, the
re-step decision of the coupling, the warm start's fit, the day's sums -- on named cases and
generated ones, and bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

from power import WessConfig, build_network, load_network, with_wess
from power.ledger import ACC_FIELDS, EnergyLedger
from tests.power.conftest import make_cfg, wess_dict

TOL_W = 100.0


def babylon(wess=False):
    cfg = load_network("data/networks/babylon.yaml")
    if wess:
        cfg = with_wess(cfg, [WessConfig(**wess_dict("W1", 11426.0, 40, 2400, 0.95, 0.95, 0.1,
                                                     0.9, 0.5)),
                              WessConfig(**wess_dict("W2", 24623.0, 40, 2400, 0.95, 0.95, 0.1,
                                                     0.9, 0.85))])
    return build_network(cfg, backend="numba")


def random_tick(rng, net, n):
    tr = rng.integers(0, net.tracks, n)
    x = rng.uniform(net.line_start_m, net.line_end_m, n)
    p = np.where(rng.random(n) < 0.35, -rng.uniform(3e5, 5e6, n), rng.uniform(3e5, 8.2e6, n))
    return tr, x, p


def expected_restep(snap, p, aux, ok):
    """netsim.coupling.NetworkSupply.solve_tick's rule on a Snapshot."""
    if ok is None or not snap.terms().traction_curtailed_w > TOL_W:
        return np.zeros(len(p), bool), None
    cut = (snap.curtailed_w > np.maximum(TOL_W, 1e-5 * np.abs(p))) & ok
    return cut, np.maximum(0.0, snap.granted_power_w - aux)


def assert_same(work, snap):
    n, m = snap.n_trains, snap.voltage_v.shape[0]
    assert work.n == n
    np.testing.assert_array_equal(work.wf[0, :m], snap.voltage_v)
    np.testing.assert_array_equal(work.wf[1, :m], snap.current_a)
    np.testing.assert_array_equal(work.wi[0, :m], snap.state)
    np.testing.assert_array_equal(work.out[:16], snap.ledger_array())
    np.testing.assert_array_equal(work.soc_after, snap.soc)
    assert work.iterations == snap.iterations
    back = work.snapshot()
    for name in ("voltage_v", "current_a", "bus_voltage_v", "substation_current_a",
                 "substation_conducting", "chainage_m", "track", "requested_w", "soc"):
        np.testing.assert_array_equal(getattr(back, name), getattr(snap, name))
    np.testing.assert_array_equal(np.array(back.terms()), np.array(snap.terms()))
    np.testing.assert_array_equal(np.array(work.terms()), np.array(snap.terms()))


@pytest.mark.parametrize("wess", [False, True])
def test_the_fast_path_is_the_snapshot_path_bit_for_bit(wess):
    net = babylon(wess)
    work = net.tick_work(capacity=2)          # grown on the way
    rng = np.random.default_rng(21 + wess)
    cuts = 0
    for trial in range(150):
        n = int(rng.integers(1, 25))
        tr, x, p = random_tick(rng, net, n)
        rate = np.full(n, 8.2e6)
        aux = rng.uniform(1e5, 3e5, n)
        ok = None if trial % 5 == 0 else rng.random(n) < 0.8
        soc = net.initial_state() if not wess else rng.uniform(0.1, 0.9, net.n_wess)
        imax = np.where(rng.random(n) < 0.5, 11000.0, np.inf)
        vcut = np.where(rng.random(n) < 0.5, 500.0, np.nan)
        snap = net.solve(tr, x, p, soc, 1.0, rating_w=rate, max_current_a=imax, cutout_v=vcut)
        work.aux_w, work.restep_ok, work.curtail_tol_w = aux, ok, TOL_W
        assert net.solve(tr, x, p, soc, 1.0, rating_w=rate, max_current_a=imax, cutout_v=vcut,
                         out=work) is work
        assert_same(work, snap)
        cut, cap = expected_restep(snap, p, aux, ok)
        assert work.n_restep == cut.sum()
        if cut.any():
            cuts += 1
            np.testing.assert_array_equal(work.restep_mask, cut)
            np.testing.assert_array_equal(work.restep_cap_w[cut], cap[cut])
            assert np.isnan(work.restep_cap_w[~cut]).all()
    assert cuts > 10                 # the generated cases do curtail (8.2 MW trains)


def test_a_named_case_two_substations_one_train_curtailed():
    """One 8 MW train half-way between two 800 V substations 6 km apart (0.05 Ohm each, 0.03
    Ohm/km loop): well below the 600 V current-limit voltage, it is cut and re-runs."""
    net = build_network(make_cfg([(0.0, 800.0, 0.05, False), (6000.0, 800.0, 0.05, False)],
                                 line=(0.0, 6000.0), third=0.02, ret=0.01), backend="numba")
    work = net.tick_work()
    p = np.array([8e6])
    snap = net.solve([0], [3000.0], p, rating_w=p)
    work.aux_w, work.restep_ok, work.curtail_tol_w = np.array([2e5]), np.array([True]), TOL_W
    net.solve([0], [3000.0], p, rating_w=p, out=work)
    assert_same(work, snap)
    assert snap.train_voltage_v[0] < 600.0 and work.n_restep == 1
    assert work.restep_cap_w[0] == max(0.0, snap.granted_power_w[0] - 2e5)


def test_the_warm_start_fits_only_the_same_trains_and_gives_the_warm_snapshot():
    net = babylon()
    work = net.tick_work()
    work.max_move_m = 60.0
    rng = np.random.default_rng(5)
    tr, x, p = random_tick(rng, net, 8)
    x = np.clip(x, 0.0, net.line_end_m - 100.0)
    prev = net.solve(tr, x, p)
    net.solve(tr, x, p, out=work)
    # moved 30 m, powers 3 % up: warm, and the answer of the warm Snapshot solve
    x2, p2 = x + 30.0, p * 1.03
    snap = net.solve(tr, x2, p2, warm=prev)
    net.solve(tr, x2, p2, warm=work, out=work)
    assert work.warm_started
    assert_same(work, snap)
    # no fit: one train 100 m on, another track, another count; or warm not asked
    for tr3, x3, p3, warm in ((tr, x2 + np.r_[100.0, np.zeros(7)], p2, work),
                              (1 - tr, x2, p2, work), (tr[:7], x2[:7], p2[:7], work),
                              (tr, x2, p2, None)):
        net.solve(tr, x2, p2, out=work)                   # back to the stored solution
        net.solve(tr3, x3, p3, warm=warm, out=work)
        assert not work.warm_started
        assert_same(work, net.solve(tr3, x3, p3))


@pytest.mark.parametrize("wess", [False, True])
def test_the_days_sums_are_the_ledgers_bit_for_bit(wess):
    """tick_finish over a run of ticks = EnergyLedger.add of their snapshots; the substation
    rows and the burnt-regeneration events are the snapshots' (the event store grows)."""
    net = babylon(wess)
    work = net.tick_work()
    led = EnergyLedger()
    acc = np.zeros(len(ACC_FIELDS))
    acc[ACC_FIELDS.index("min_train_voltage_v")] = np.inf
    acc[ACC_FIELDS.index("max_train_voltage_v")] = -np.inf
    rows = np.zeros((60, 2, len(net.sub_names)))
    soc_rows = np.zeros((60, net.n_wess), np.float32)
    burn = np.zeros((4, 1))
    nburn = 0
    events = []
    rng = np.random.default_rng(8)
    soc = net.initial_state()
    for k in range(60):
        n = int(rng.integers(1, 12))
        tr, x, p = random_tick(rng, net, n)
        p = np.where(p < 0, 3 * p, p)           # strong braking: some regeneration burnt
        dt = float(rng.choice([0.5, 1.0, 2.0]))
        snap = net.solve(tr, x, p, soc, dt)
        led.add(snap, dt)
        net.solve(tr, x, p, soc, dt, out=work)
        while True:
            nb, above = work.book(acc, rows, soc_rows, k, burn, nburn, 10.0 * k, dt)
            if nb >= 0:
                break
            burn = np.concatenate([burn, np.zeros_like(burn)], axis=1)
        nburn = nb
        assert above == (not snap.min_train_voltage_v < net.v_cl
                         and not snap.terms().traction_curtailed_w > 0.0)
        np.testing.assert_array_equal(rows[k, 0], snap.substation_current_a)
        np.testing.assert_array_equal(rows[k, 1], snap.bus_voltage_v[net.sub_bus])
        np.testing.assert_array_equal(soc_rows[k], snap.soc.astype(np.float32))
        b = snap.burnt_w
        events += [(10.0 * k, x[q], tr[q], b[q]) for q in np.flatnonzero(b > 0)]
        soc = snap.soc
    got = EnergyLedger()
    got.set_sums(acc)
    assert got == led
    assert len(events) > 5 and nburn == len(events)
    np.testing.assert_array_equal(burn[:, :nburn], np.array(events, float).T)


def test_bad_input_is_refused():
    net = babylon()
    work = net.tick_work()
    with pytest.raises(ValueError, match="track 2 is not in 0..1"):
        net.solve([2], [1000.0], [1e6], out=work)
    with pytest.raises(ValueError, match="one length"):
        net.solve([0, 1], [1000.0, 2000.0], [1e6], out=work)
    with pytest.raises(ValueError, match="outside the line"):
        net.solve([0], [net.line_end_m + 10.0], [1e6], out=work)
    with pytest.raises(ValueError, match="dt_s must be positive"):
        net.solve([0], [1000.0], [1e6], dt_s=0.0, out=work)
    assert work.n == -1                        # nothing stored
    with pytest.raises(ValueError, match="compiled backend"):
        build_network(load_network("data/networks/babylon.yaml"), backend="numpy").tick_work()


def test_no_trains_is_the_no_load_snapshot():
    net = babylon(wess=True)
    work = net.tick_work()
    net.solve([], [], [], out=work)
    assert_same(work, net.solve([], [], []))


@pytest.mark.parametrize("wess", [None, "data/networks/babylon_wess_example.yaml"])
def test_the_coupled_supply_gives_the_snapshot_paths_answers(wess, monkeypatch):
    """netsim.coupling.NetworkSupply on the fast path and on the Snapshot path (FAST = False),
    over ticks with trains joining, re-steps and burnt regeneration: the same answers, day
    summary and series, to the bit."""
    import netsim.coupling as coupling
    from netsim.line import load_line
    line = load_line("data/lines/babylon.yaml")
    rng = np.random.default_rng(4)
    ticks = []
    x = rng.uniform(500.0, 20000.0, 4)
    tr = rng.integers(0, 2, 4)
    for k in range(80):
        if k == 40:
            x, tr = np.append(x, 1000.0), np.append(tr, 0)
        n = len(x)
        p = np.where(rng.random(n) < 0.3, -rng.uniform(1e6, 9e6, n), rng.uniform(1e6, 8.2e6, n))
        ok = rng.random(n) < 0.9 if k % 7 else None
        ticks.append((tr.copy(), x.copy(), p, ok))
        x = x + rng.uniform(0.0, 30.0, n)

    def day(fast):
        monkeypatch.setattr(coupling, "FAST", fast)
        sup = coupling.NetworkSupply.from_files(None, wess, line)
        assert (sup._work is not None) == fast
        answers = []
        for k, (tr, x, p, ok) in enumerate(ticks):
            n = len(x)
            args = (tr, x, p, np.full(n, 8.2e6), np.full(n, 2.5e5))
            res = sup.solve_tick(*args, ok, float(k), 1.0)
            answers.append(res)
            if res.restep is not None:            # a re-run at the caps
                p2 = np.where(res.restep, res.power_cap_w + 2.5e5, p)
                answers.append(sup.solve_tick(tr, x, p2, *args[3:], None, float(k), 1.0))
            sup.finish_tick()
        sup.finish_day(0.0)
        return answers, sup.summary(), sup.series()

    got, ref = day(True), day(False)
    assert len(got[0]) == len(ref[0]) > len(ticks)          # some ticks re-stepped
    for a, b in zip(got[0], ref[0]):
        np.testing.assert_array_equal(a.voltage_v, b.voltage_v)
        assert (a.restep is None) == (b.restep is None)
        if a.restep is not None:
            np.testing.assert_array_equal(a.restep, b.restep)
            np.testing.assert_array_equal(a.power_cap_w[a.restep], b.power_cap_w[b.restep])
    assert got[1] == ref[1]
    assert got[1]["regen_burnt_kwh"] > 0
    assert got[2].keys() == ref[2].keys()
    for key in ref[2]:
        np.testing.assert_array_equal(got[2][key], ref[2][key])
        assert got[2][key].dtype == ref[2][key].dtype and got[2][key].shape == ref[2][key].shape


def test_a_failed_compiled_solve_goes_to_the_snapshot_path(monkeypatch):
    """A cold failure of the compiled call is handed to the Snapshot path (its diagnosis, or
    its answer by spilling: here it solves) and loaded; a warm one is raised for the caller
    to solve cold (netsim.coupling counts it in warm_failures)."""
    import netsim.coupling as coupling
    from netsim.foundation.errors import ConvergenceError
    from netsim.line import load_line
    from power import _kernel
    net = babylon()
    work = net.tick_work()
    tr, x, p = np.array([0, 1]), np.array([4000.0, 9000.0]), np.array([5e6, -2e6])
    real = _kernel.tick_solve
    monkeypatch.setattr(_kernel, "tick_solve", lambda *a: 1 + (8 if a[14] else 0))
    net.solve(tr, x, p, out=work)
    assert_same(work, net.solve(tr, x, p))
    with pytest.raises(ConvergenceError) as ei:
        net.solve(tr, x, p, warm=work, out=work)
    assert ei.value.warm_started
    # the supply: the warm attempt fails, the cold one (real kernel) answers
    monkeypatch.setattr(_kernel, "tick_solve", real)
    sup = coupling.NetworkSupply.from_files(None, None, load_line("data/lines/babylon.yaml"))
    args = (tr, x, p, np.full(2, 8.2e6), np.full(2, 2e5), None, 0.0, 1.0)
    sup.solve_tick(*args)
    sup.finish_tick()
    monkeypatch.setattr(_kernel, "tick_solve", lambda *a: 1 + 8 if a[14] else real(*a))
    res = sup.solve_tick(*args)
    assert sup.warm_failures == 1 and sup.solves == 2
    np.testing.assert_array_equal(res.voltage_v, net.solve(tr, x, p, rating_w=args[3])
                                  .train_voltage_v)


def _regen_ticks(rng, net, count):
    """Ticks where braking trains block rectifiers (patterns other than all conducting)."""
    for _ in range(count):
        n = int(rng.integers(1, 12))
        tr = rng.integers(0, net.tracks, n)
        x = rng.uniform(net.line_start_m, net.line_end_m, n)
        p = np.where(rng.random(n) < 0.7, -rng.uniform(1e6, 6e6, n), rng.uniform(1e5, 2e6, n))
        yield tr, x, p


@pytest.mark.parametrize("subs", [12, 70])
def test_a_rectifier_pattern_missing_from_the_cache_is_filled_and_the_solve_repeated(subs):
    """The compiled solve makes no arrays: a rectifier pattern its cache lacks ends it (status
    7, the pattern's place in the scratch), the caller computes it (bus_fill) and solves
    again. The answers are the Snapshot path's on a network of its own cache, bit for bit;
    70 substations need two 62-bit words a pattern."""
    from power import _kernel
    cfg = make_cfg([(1000.0 * k, 830.0 - 3.0 * (k % 4), 0.02, False) for k in range(subs)],
                   tracks=2, line=(0.0, 1000.0 * subs))
    net, ref = build_network(cfg, backend="numba"), build_network(cfg, backend="numba")
    ckey = net._bus_cache[0]
    words = (subs + 61) // 62
    slots = net._bus_cache[1].shape[0]
    assert ckey.shape[0] == words * slots + 2 and slots & (slots - 1) == 0
    assert slots >= 2 * net.max_outer
    work = net.tick_work()
    rng = np.random.default_rng(subs)
    solves = 0
    for tr, x, p in _regen_ticks(rng, net, 40):
        snap = ref.solve(tr, x, p, None, 1.0)
        work.aux_w, work.restep_ok, work.curtail_tol_w = np.zeros(len(p)), None, TOL_W
        net.solve(tr, x, p, None, 1.0, out=work)
        assert_same(work, snap)
        solves += 1
    fills = int(ckey[-1])
    assert 0 < fills < solves * net.max_outer
    # the last tick's patterns are in the cache now: found again, not filled again
    net.solve(tr, x, p, None, 1.0, out=work)
    assert int(ckey[-1]) == fills
    assert_same(work, snap)
    # the raw call on an empty cache: status 7 and where the pattern is
    fresh = build_network(cfg, backend="numba")
    w2 = fresh.tick_work()
    tr, x, p = np.zeros(3, np.int64), np.array([2500.0, 2600.0, 2700.0]), np.full(3, -6e6)
    n = 3
    args = (fresh._pack_f, fresh._pack_i, fresh._pack_m, tr, x, p, p, np.full(n, np.inf),
            np.full(n, np.nan), np.zeros(n), w2._no_restep, fresh.initial_state(), 1.0, 60.0,
            False, False, TOL_W, w2.wf, w2.wi, w2.wb, w2.out, np.empty(n), *fresh._bus_cache,
            w2.sf, w2.si, w2.sb)
    code = _kernel.tick_solve(*args)
    assert code & 7 == 7
    oc = int(w2.out[_kernel.O_ELEM])
    ns = len(fresh.sub_names)
    pattern = w2.sb[oc:oc + ns].copy()
    assert not pattern.all()                  # (the first pass, all conducting: precomputed)
    fkey = fresh._bus_cache[0]
    before = int(fkey[-1])
    assert _kernel._bus_find(pattern, 0, ns, fkey, words) == -1
    _kernel.bus_fill(fresh._pack_f, fresh._pack_i, fresh._pack_m, w2.sb, oc, *fresh._bus_cache)
    assert int(fkey[-1]) == before + 1
    assert _kernel._bus_find(pattern, 0, ns, fkey, words) >= 0
    while code & 7 == 7:
        oc = int(w2.out[_kernel.O_ELEM])
        _kernel.bus_fill(fresh._pack_f, fresh._pack_i, fresh._pack_m, w2.sb, oc,
                         *fresh._bus_cache)
        code = _kernel.tick_solve(*args)
    assert code & 7 == 0
    snap = ref.solve(tr, x, p, None, 1.0)
    np.testing.assert_array_equal(w2.wf[0, :n], snap.voltage_v)


def test_the_cache_of_rectifier_patterns_empties_when_half_full_and_keeps_finding():
    """bus_fill stores a pattern at its hash's first free slot and empties the cache when
    half of it is used (no slot is ever evicted under a solve that is filling); every stored
    pattern is found, none twice, and the matrices are those of the pattern."""
    from power import _kernel
    cfg = make_cfg([(1000.0 * k, 830.0, 0.02, False) for k in range(9)], line=(0.0, 9000.0))
    net = build_network(cfg, backend="numba")
    ckey, czb, cv0b = (np.full(16 * 1 + 2, -1, np.int64), np.zeros((16,) + net._bus_cache[1].shape[1:]),
                       np.zeros((16, net._bus_cache[2].shape[1])))
    ckey[-2:] = 0
    rng = np.random.default_rng(5)
    pats = [rng.random(9) < 0.5 for _ in range(40)]
    cleared = 0
    for q, pat in enumerate(pats):
        had, stores, since = _kernel._bus_find(pat, 0, 9, ckey, 1) >= 0, int(ckey[-1]), int(ckey[-2])
        _kernel.bus_fill(net._pack_f, net._pack_i, net._pack_m, pat, 0, ckey, czb, cv0b)
        assert int(ckey[-1]) == stores + (not had)          # a pattern held is not stored twice
        assert 1 <= ckey[-2] <= 8                           # half of 16 at most
        cleared += int(ckey[-2]) < since
        s = _kernel._bus_find(pat, 0, 9, ckey, 1)
        assert s >= 0
        zb, v0b, geff, island = _kernel._bus(net.bus.y_cond, net.sub_bus, net.bus.g, net.sub_e, pat)
        np.testing.assert_array_equal(czb[s], zb)
        np.testing.assert_array_equal(cv0b[s], v0b)
        # the patterns stored since the cache was emptied are all found
        since = int(ckey[-2])
        for p in pats[max(0, q + 1 - since):q + 1]:
            assert _kernel._bus_find(p, 0, 9, ckey, 1) >= 0
    assert cleared >= 3                    # (40 patterns through 8 places)
