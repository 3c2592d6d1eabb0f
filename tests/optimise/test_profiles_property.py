"""The optimiser's properties on generated trains and lines (issue #14), the fast part: short
sections at both ends of the running-time range. The sweep over 200+ cases, with the worst
gaps, is bench/bench_profiles_property.py; the check itself is optimise/profiles/property.py."""

from __future__ import annotations

import pytest

from optimise.profiles.cases import random_case
from optimise.profiles.property import check_case
from netsim.line import LineFile
from netsim.vehicle import VehicleFile


def test_generated_cases_are_valid_inputs_and_reproducible():
    for seed in range(30):
        c = random_case(seed)
        VehicleFile.model_validate(c.vehicle)          # within the schemas' domain
        LineFile.model_validate(c.line)
        assert random_case(seed).line == c.line and random_case(seed).vehicle == c.vehicle
    grades = [g["grade_permille"] for s in range(30) for g in random_case(s).line["gradients"]]
    assert max(grades) > 30 and min(grades) < -30      # steep grades are drawn


# (seed, running time / flat-out, receptivity): a power-limited 141 km/h train, a strong
# short-haul EMU without and with regeneration, a light train on a hilly section
CASES = [(2, 1.02, 1.0), (2, 1.5, 0.0), (1001, 1.02, 0.0), (1001, 1.5, 1.0), (1007, 1.2, 1.0)]
LENGTH_M = (800.0, 3000.0)


@pytest.mark.parametrize("seed,factor,rec", CASES)
def test_dp_meets_time_and_is_no_worse_than_coasting_or_the_ga(seed, factor, rec):
    r = check_case(seed, factor, rec, length_m=LENGTH_M, fine=False)
    assert not r.failures, (r.describe, r.failures)
    assert r.dp_status == "ok" and r.dp_time_s <= r.running_time_s + 1e-9


@pytest.mark.parametrize("seed,factor,rec", [
    (2, 1.02, 1.0),
    # a former failure (the two grids' plans 2.5 % apart in the kernel): it holds since the
    # kernel holds a plan's speed on a down-grade instead of running away (issue #13)
    (1007, 1.2, 1.0),
])
def test_dp_within_one_percent_of_a_grid_twice_as_fine(seed, factor, rec):
    r = check_case(seed, factor, rec, length_m=LENGTH_M, ga=False)
    assert abs(r.gap_fine) <= 0.01, (r.describe, r.dp_kwh, r.fine_kwh)


@pytest.mark.parametrize("seed,factor,rec", [
    # former sweep failures: the DP brakes gently down a -40 permille grade while its speed
    # rises (regenerating at 0.5 beats braking the speed off at the stop); exported as a power
    # command to the run's highest speed, the kernel powered up to it on the down-grade
    # (GA 10.79 kWh cheaper than the DP's 12.81, the DP's own estimate 10.36)
    (1040, 1.1712661896204208, 0.5),
    # all down-grade, no receiver: 3.37 kWh against 3.11 on the grid twice as fine (7.9 %)
    (1006, 1.1562257432960137, 0.0),
])
def test_down_grade_braking_runs_are_exported_without_traction(seed, factor, rec):
    r = check_case(seed, factor, rec, length_m=(800.0, 5000.0), ga=seed == 1040)
    assert not r.failures, (r.describe, r.failures)


@pytest.mark.parametrize("seed,factor", [(1085, 1.2269050727907842), (1097, 1.479904264421171)])
def test_coasting_point_kept_in_the_time_window_down_a_limited_grade(seed, factor):
    """Former sweep failures (rec 0): down a grade at a speed limit, coasting from anywhere
    before some point runs at the limit, costs the same and takes the same time; moving the
    coasting point to the earliest of them left the time window (1.44 s and 29 s early,
    "not converged")."""
    r = check_case(seed, factor, 0.0, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.running_time_s - 0.5 <= r.dp_time_s <= r.running_time_s, r.failures


def test_electric_braking_plan_meets_its_time():
    """Former sweep failure (seed 1063, rec 1, 1.21 x flat-out): the electric law's grid pairs
    braked up to 1/0.9 x the electric brake's rate, faster than the kernel, so the electric
    plan arrived 7 s late and the service plan (20.44 kWh) was kept; the grid twice as fine
    found the electric one at 17.72 kWh."""
    from optimise.profiles.dp import optimise_dp
    c = random_case(1063, (800.0, 5000.0))
    o = optimise_dp(c.tp, c.path, 106.58565046208771, 1.0, braking="electric")
    assert o.ok, o.problem
    assert o.net_energy_kwh < 18.0


# ---- former sweep failures of the export (bench/bench_profiles_property.py 200 1000): the
# kernel's run of the exported plan was far from the DP's own path

def _dp_and_kernel(seed: int, factor: float, rec: float, braking: str = "auto"):
    from netsim.driving import flat_out_run
    from optimise.profiles.dp import optimise_dp
    c = random_case(seed, (800.0, 5000.0))
    regen = rec > 0 and c.tp.regen_max_power_w > 0
    T = factor * flat_out_run(c.tp, c.path, regen=regen).running_time_s
    return T, optimise_dp(c.tp, c.path, T, rec, braking=braking)


def test_power_steps_split_a_hold_then_a_rise_and_merge_chatter():
    """A powering run that holds 16 m/s and later rises to 17.4 is two power commands (the
    second where the rise starts); rises within the band after a hold are one step."""
    import numpy as np
    from optimise.profiles.dp import _power_steps
    v = np.array([0.0, 8.0, 14.0, 16.0] + [16.0] * 10 + [16.5, 17.0, 17.4])
    assert _power_steps(v, 0, len(v) - 1, 0.25, 3) == [(0, 16.0), (13, 17.4)]
    chatter = np.array([0.0, 8.0, 16.0] + [16.0, 16.1] * 8)
    assert _power_steps(chatter, 0, len(chatter) - 1, 0.25, 3) == [(0, 16.1)]


def test_hold_then_rise_before_a_restriction_is_exported_as_a_staircase():
    """Seed 1104 (rec 0): power to 14.6 m/s, coast 40 m into a 47 km/h restriction, hold
    12.99 m/s through it, then power to 17.8 m/s. One power command to the run's top speed
    (18.75 m/s) drove through the restriction by braking: 63.5 kWh in the kernel for the DP's
    59.6 (5.5 % from the grid twice as fine); now within 0.5 % of the DP's estimate."""
    T, o = _dp_and_kernel(1104, 1.236509065991014, 0.0)
    assert o.ok, o.problem
    assert o.net_energy_kwh <= 1.005 * o.info["dp_energy_kwh"], (o.net_energy_kwh, o.info["dp_energy_kwh"])


def test_traction_pulses_kept_where_the_coast_to_the_stop_would_stall():
    """Seed 1124 (rec 0, +21.7 permille throughout, 41.7 km/h before the stop): the DP coasts
    to the stop with short traction pulses; without them the kernel's coast stalls or, with a
    later coasting point, meets the limit and arrives early, so the coasting point could not
    meet T and a common speed scale did it: 121.8 kWh, 4.7 % dearer than the coasting plan
    (116.1); the plan with the pulses is fitted too and kept."""
    T, o = _dp_and_kernel(1124, 1.198408707322427, 0.0)
    assert o.ok, o.problem
    assert o.net_energy_kwh <= 116.0 and o.net_energy_kwh <= 1.005 * o.info["dp_energy_kwh"]


def test_electric_plan_runs_in_the_kernel_at_the_dps_time():
    """Seed 1127 (rec 0.5, a 18 m long 40 km/h restriction, an electric brake whose force limit
    gives 0.4 m/s^2 at low speed): the DP's electric-law plan took 148.1 s in the kernel for
    the DP's 135.5 s, for two causes: the 2-stage acceleration out of the restriction was
    absorbed into the coast around it (the kernel coasted on at 11.2 m/s), and the DP braked
    into the stop at up to the comfort rate where the kernel's electric stopping curve is
    gentler. Now the kernel is not later than the DP (it is 2.2 s earlier: the DP still brakes
    into the stop from grid levels a little early, see docs/optimiser.md)."""
    from netsim.driving import flat_out_run
    from optimise.profiles.dp import (Resolution, _Kernel, build_problem, plan_from_solution,
                                      solve_for_time)
    c = random_case(1127, (800.0, 5000.0))
    T = 1.164820719000035 * flat_out_run(c.tp, c.path, regen=True).running_time_s
    prob = build_problem(c.tp, c.path, 0.5, Resolution(), braking="electric")
    sol, _, _ = solve_for_time(prob, T)
    v_cap = min(c.tp.max_speed_m_per_s, max(c.path.limit_m_per_s))
    plan = plan_from_solution(sol, regen=True, v_cap=v_cap, braking="electric",
                              dv_m_per_s=float(prob.v[1] - prob.v[0]))
    t_kernel = _Kernel(c.tp, c.path, 0.5, 0.5)(plan).time_s
    assert -3.0 < t_kernel - sol.time_s < 0.5, (t_kernel, sol.time_s)


# ---- causes fixed in the round that brought the sweep from 35 to 10 failures of 200 (each
# test fails without its fix; factors and receptivities are the sweep's for the seed)

def _sweep_draw(seed: int) -> tuple[float, float]:
    import numpy as np
    rng = np.random.default_rng([seed, 14])
    return float(rng.uniform(1.02, 1.5)), float(rng.choice([0.0, 0.5, 1.0]))


def test_braking_ramp_down_a_grade_is_followed_by_coast_and_hold_steps():
    """Seed 1167 (rec 1): the DP brakes down 29 permille while its speed rises 19.3 -> 28.9 m/s,
    then climbs 35 permille. Exported as one hold at the run's time-mean speed (23.3 m/s) the
    train met the climb 5.6 m/s slow, the fit powered up it: -12.6 kWh against the DP's
    -24.6. The ramp as coast-and-hold steps (export "following the grade") gives -19.5."""
    factor, rec = _sweep_draw(1167)
    T, o = _dp_and_kernel(1167, factor, rec)
    assert o.ok, o.problem
    assert o.net_energy_kwh < -18.0, (o.net_energy_kwh, o.info["export"])


def test_long_plan_local_search_reaches_the_2x_grids_optimum():
    """Seed 1167 (rec 1, 4.8 km, a braking ramp down 29 permille exported as 22 commands): the
    local search restarted at the first command after every drop and its 640 runs ended in
    the first pass (the last hold and coast never tried), and the time knob's own position
    was never moved: -19.55 kWh against the 2x grid's -20.30 (+3.7 %). With a pass that goes
    on after a drop, a budget that grows with the plan's commands and the knob moved (another
    coast re-fitting the time) both grids reach one 5-command plan, -20.88 kWh."""
    factor, rec = _sweep_draw(1167)
    T, o = _dp_and_kernel(1167, factor, rec)
    assert o.ok, o.problem
    assert o.net_energy_kwh < -20.67, (o.net_energy_kwh, [c.__dict__ for c in o.plan.commands])


def test_traction_never_slows_the_train_below_full_effort():
    """Seed 1036 (rec 0, 1.04 x flat-out): the DP slowed for a 52 km/h restriction on a
    39 permille climb under part traction, which the kernel drives as full power and braking
    at the restriction: 1.30 % dearer than the grid twice as fine (which coasts there)."""
    factor, rec = _sweep_draw(1036)
    r = check_case(1036, factor, rec, ga=False)
    assert abs(r.gap_fine) <= 0.01, (r.dp_kwh, r.fine_kwh)


def test_local_search_brings_both_grids_to_one_kernel_optimum():
    """Seed 1003 (level track, rec 0.5, 1.03 x flat-out): the default grid's plan and the 2x
    grid's differ in their first target (19.6 / 19.0 m/s) and the end of the hold at a
    restriction (2075 / 1772 m); one speed scale and one coasting point could not move
    either: 16.37 against 16.20 kWh (1.03 %). The local search reaches 16.21."""
    factor, rec = _sweep_draw(1003)
    r = check_case(1003, factor, rec, ga=False)
    assert abs(r.gap_fine) <= 0.005 and r.dp_kwh < 16.25, (r.dp_kwh, r.fine_kwh)


def test_rolling_start_down_a_steep_grade_is_a_short_burst_then_a_roll():
    """Seed 1058 (rec 0, -34 permille at the start): full effort to the DP's first speed and a
    hold cost 0.31 kWh where the GA's one tick of power and a roll cost 0.054; the burst and
    its coast move together in the local search and a knob may sit 0.1 m after the command
    before it."""
    factor, rec = _sweep_draw(1058)
    T, o = _dp_and_kernel(1058, factor, rec)
    assert o.ok, o.problem
    assert o.net_energy_kwh < 0.08, o.net_energy_kwh


def test_rolling_start_burst_targets_the_top_speed():
    """Seed 1089 (rec 0, -36 permille): the rolling start's burst to the DP's first speed
    (3.4 m/s) then held it, braking down the grade, so its end did not set the time and the
    fit on the 2x grid failed: 0.191 kWh against 0.108 on the default grid (-5.9 %)."""
    factor, rec = _sweep_draw(1089)
    r = check_case(1089, factor, rec, ga=False)
    assert abs(r.gap_fine) <= 0.01, (r.dp_kwh, r.fine_kwh)


def test_a_fit_far_from_the_time_window_is_not_taken_as_the_answer():
    """Seed 1092 (rec 0): the rolling-start export cannot meet T (no burst: 0.6 s late; one
    tick: 1.5 s early) and its speed-scale fit ended 2.3 s early; ranked by energy alone it
    was kept and the result was "not converged". A candidate more than 0.5 s early ranks
    after every fitted one."""
    factor, rec = _sweep_draw(1092)
    T, o = _dp_and_kernel(1092, factor, rec)
    assert o.ok, o.problem
    assert T - 0.5 <= o.running_time_s <= T


def test_lambda_search_stops_where_more_price_buys_no_time():
    """Seed 1167 under the electric law (rec 1): the DP's fastest path (279.7 s) cannot meet
    T (267.1 s); the search used to multiply lambda by 10 up to 1e10 J/s (6-8 solves of
    nearly the same path). It stops once a decade of lambda gains under 5 % of the gap."""
    from netsim.driving import flat_out_run
    from optimise.profiles.dp import Resolution, build_problem, solve_for_time
    factor, rec = _sweep_draw(1167)
    c = random_case(1167, (800.0, 5000.0))
    T = factor * flat_out_run(c.tp, c.path, regen=True).running_time_s
    sol, hist, slow = solve_for_time(build_problem(c.tp, c.path, rec, Resolution(), braking="electric"), T)
    assert sol.time_s > T and slow is None
    assert len(hist) <= 5 and max(h["lambda_j_per_s"] for h in hist) <= 1e9, [h["lambda_j_per_s"] for h in hist]


def test_electric_plans_down_a_grade_the_electric_brake_cannot_hold_are_driven():
    """Seed 1245 (rec 0.5, 34 permille down into the stop, an electric brake that cannot hold
    the train there): the kernel's electric stopping curve raised a math domain error
    (netsim.tps.Curve.braking) and the optimiser crashed. The curve now blends in the service
    brake where the electric one gives no deceleration, so the electric-law plans are driven
    and compared (none is listed in info["kernel_errors"]), and the plan meets its time."""
    factor, rec = _sweep_draw(1245)
    T, o = _dp_and_kernel(1245, factor, rec, braking="electric")
    assert o.ok, o.problem
    assert o.info["kernel_errors"] == [] and o.info["braking"] == "electric"
    assert abs(o.running_time_s - T) <= 0.5


def test_ga_answer_is_held_to_the_dps_time_window():
    """Former sweep failure (seed 1092, rec 0, 1.28 x flat-out, a start down a steep grade):
    "GA cheaper by 6.96 %". The GA returns its best plan that is not late however early: its
    answer (0.045 kWh) arrives 1.56 s before T, where the DP's answer would be "not
    converged" (the window is [T - 0.5 s, T]; the kernel's 0.5 s tick quantises the start:
    a roll arrives late, one tick of power early). The GA is compared only where its answer
    meets T by the DP's rule, or where its coasting-termination speed lowered puts it in the
    window (here none does: the time jumps across it); a GA answer inside the window is
    still compared (seed 2)."""
    r = check_case(1092, 1.2794487094456646, 0.0, length_m=(800.0, 5000.0), fine=False)
    assert r.running_time_s - r.ga_time_s > 0.5          # the GA's answer is early ...
    assert r.ga_kwh != r.ga_kwh and not r.failures, r.failures   # ... and not compared (nan)
    assert r.dp_status == "ok" and r.running_time_s - 0.5 <= r.dp_time_s <= r.running_time_s
    r2 = check_case(2, 1.02, 1.0, length_m=LENGTH_M, fine=False)
    assert r2.ga_kwh == r2.ga_kwh and r2.running_time_s - 0.5 <= r2.ga_time_s <= r2.running_time_s


def test_local_search_drops_a_command_the_other_grid_has_not():
    """Former sweep failure (seed 1161, rec 1, 1.10 x flat-out, down a -20 permille hill):
    +14.0 % from the grid twice as fine. The default grid's plan powered to 17.7 m/s, held
    it from 339 m and coasted from 952 m (-19.9 kWh); the fine grid's powered to 19.8 m/s and
    coasted from 110 m (-23.1 kWh). The hold command changed nothing but blocked a higher
    first target, and no move of speeds or points removes a command: the local search drops
    one (kept at equal energy), after which both grids reach one kernel optimum."""
    r = check_case(1161, 1.0956896041246602, 1.0, length_m=(800.0, 5000.0), ga=False)
    assert abs(r.gap_fine) <= 0.01, (r.dp_kwh, r.fine_kwh)
    assert r.dp_kwh < -23.0 and r.dp_status == "ok"


def test_local_search_drops_commands_before_its_run_budget_ends():
    """Former sweep failure (seed 1021, rec 1, 1.04 x flat-out): +4.2 % from the grid twice as
    fine. With the drop tried last of a command's moves the 160 kernel runs were spent on
    speeds and points first; tried first, the default grid's plan lands within 0.1 %."""
    r = check_case(1021, 1.0413717547253316, 1.0, length_m=(800.0, 5000.0), ga=False)
    assert abs(r.gap_fine) <= 0.01, (r.dp_kwh, r.fine_kwh)


def test_local_search_may_drop_the_time_knob_for_the_coasting_point_before_it():
    """Seed 1198 (rec 0.5, 1.11 x flat-out; a -34 permille descent to the stop): the default
    grid's plan coasted from 1996 m down the descent (2.65 kWh, +12.7 % from the grid twice as
    fine); dropping that coast (the time knob; the coasting point before it fits T) holds the
    power command's speed to the stop: 2.13 kWh. (The fine grid, 1.84 kWh, has a different
    path through the 52 km/h restriction: still 5.6 % apart, a known failure.)"""
    r = check_case(1198, 1.1061022189795768, 0.5, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < 2.2, r.dp_kwh


def test_an_early_ga_answer_is_fitted_into_the_dps_window_and_compared():
    """Seed 1096 (rec 0.5, 1.06 x flat-out): the GA's answer arrives 1.21 s early (122.74 kWh);
    its V_c lowered until the kernel's time is in [T - 0.5 s, T] it costs 120.14 kWh, and the
    DP (116.95) is compared with that, not dropped from the GA check."""
    from optimise.profiles.property import ga_in_window
    from optimise.profiles.ga import optimise_ga
    r = check_case(1096, 1.056381569758281, 0.5, length_m=(800.0, 5000.0), fine=False)
    assert r.running_time_s - r.ga_time_s > 0.5 and r.ga_kwh == r.ga_kwh, (r.ga_time_s, r.ga_kwh)
    assert r.ga_kwh < r.ga_any_kwh and not r.failures, r.failures
    c = random_case(1096, (800.0, 5000.0))
    g = optimise_ga(c.tp, c.path, r.running_time_s, 0.5)
    assert ga_in_window(c.tp, c.path, g, 0.5) == pytest.approx(r.ga_kwh)


# ---- causes fixed in the round that brought the sweep from 8 failures of 200 (the 2x-grid
# check) down; each test fails without its fix (figures: default grid, 0.5 s tick)

def test_grid_check_fails_a_dearer_default_grid_not_a_cheaper_one():
    """Seed 1127 (rec 0.5): the default grid's plan 0.304 kWh, the 2x grid's 0.432, both on
    time: the check failed the default DP at -8.1 % for having found the better plan. It fails
    a default plan dearer than the 2x grid's by more than 1 %, and a 2x grid that is not on
    time (no reference); a 2x grid dearer than the default is its shortfall, reported."""
    from optimise.profiles.property import PropertyResult, fine_grid_failure

    def res(dp, fine, status="ok"):
        return PropertyResult(1127, "", 1.16, 0.5, 135.6, 116.4, dp, 135.6, "ok", 0.9, float("nan"),
                              fine, 1.0, scale_kwh=1.58, fine_status=status)
    cheaper, dearer = res(0.304, 0.432), res(0.432, 0.304)
    assert fine_grid_failure(cheaper) == "" and cheaper.fine_shortfall
    assert "from the grid twice as fine" in fine_grid_failure(dearer) and not dearer.fine_shortfall
    assert fine_grid_failure(res(0.304, 0.305)) == ""
    assert "late" in fine_grid_failure(res(0.432, 0.304 * 0.5, "late"))


def test_knob_price_when_coasting_earlier_is_faster():
    """Seed 1085 (rec 0, down a limited grade): moving the last coast earlier makes the run
    faster (the hold before it is slower than coasting) at the same energy. The kernel's price
    of time at the knob assumed the opposite, came out degenerate, and the DP's lambda
    screened out every move that trades time for energy: no move in 162 kernel runs,
    19.58 kWh (the 2x grid 19.12)."""
    factor, rec = _sweep_draw(1085)
    r = check_case(1085, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < 19.3, r.dp_kwh


def test_local_search_budget_grows_on_short_sections():
    """Seed 1092 (rec 0, a start down -31 permille, 2.8 km): the search was still improving the
    rolling start when its 160 kernel runs ran out (0.216 kWh, 0.45 before the price fix); a
    budget in simulated time (640 runs here) reaches 0.05 (the 2x grid 0.03)."""
    factor, rec = _sweep_draw(1092)
    r = check_case(1092, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < 0.1, r.dp_kwh


def test_dropped_command_is_refitted_not_screened():
    """Seed 1112 (rec 1): dropping the second power run and its coast changes the time by more
    than the linear price of the screen allows, so the drop was never re-fitted: 6.04 kWh;
    re-fitted, 5.96 (the 2x grid's)."""
    factor, rec = _sweep_draw(1112)
    r = check_case(1112, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < 5.99, r.dp_kwh


def test_fallback_time_knob_when_the_knob_cannot_refit():
    """Seed 1033 (rec 1): the time knob (the first coast) sits where the running time is least
    (coasting earlier or later is slower), so no move that makes the run faster or slower
    could be re-fitted by it: no move in 171 runs, -9.23 kWh (the 2x grid -9.99). The coast
    with the most authority over the time fits those moves: -9.93."""
    factor, rec = _sweep_draw(1033)
    r = check_case(1033, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < -9.8, r.dp_kwh


def test_short_sections_are_also_solved_on_shorter_stages():
    """Seed 1029 (rec 0.5, 1.8 km down -30 permille): on 20 m stages the DP's export and the
    local search end at -18.27 kWh, the grid twice as fine at -18.95 (3.6 %); the optimiser
    also runs on stages shortened in proportion to the length (9.2 m here) and keeps the
    cheaper on-time result: -18.96. The shortened grid scales with the requested one (a grid
    twice as fine stays twice as fine) and is not added above 3 km."""
    from optimise.profiles.dp import Resolution, short_section_grids
    g = short_section_grids(Resolution(), 1845.0)
    f = short_section_grids(Resolution(10.0, 0.05), 1845.0)
    assert [x.step_m for x in f] == pytest.approx([0.5 * x.step_m for x in g]) and len(g) == 2
    assert len(short_section_grids(Resolution(), 3100.0)) == 1
    factor, rec = _sweep_draw(1029)
    r = check_case(1029, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < -18.9, r.dp_kwh


def test_shorter_stages_over_the_memory_limit_are_skipped(monkeypatch):
    """The shortened grid of a short section has more stages than the requested one; where its
    arrays would pass the memory limit (bad input for the requested grid, exit 2) the
    optimiser keeps the requested grid's result instead of refusing a grid the user did not
    ask for."""
    import optimise.profiles.dp as dp
    from netsim.foundation.errors import InputError
    build = dp.build_problem

    def limited(tp, path, rec, resolution, **kw):
        if resolution.step_m < 19.0:
            raise InputError("too much memory")
        return build(tp, path, rec, resolution, **kw)
    monkeypatch.setattr(dp, "build_problem", limited)
    c = random_case(1029, (800.0, 5000.0))
    factor, rec = _sweep_draw(1029)
    from netsim.driving import flat_out_run
    T = factor * flat_out_run(c.tp, c.path, regen=True).running_time_s
    o = dp.optimise_dp(c.tp, c.path, T, rec)
    assert o.ok and [g["step_m"] for g in o.info["grids"]] == [20.0] and o.info["grids"][0]["kept"]


def test_a_drop_is_refitted_by_any_coasting_point():
    """Seed 1198 (rec 0.5, a -34 permille descent to the stop): the drops that lead to the 2x
    grid's plan could be re-fitted by neither the time knob nor the fallback knob, so they
    were not made and the search ended on another tooth of the tick's sawtooth (1.834 kWh, the
    2x grid 1.762: +1.36 %); re-fitted by any coasting point, 1.765."""
    factor, rec = _sweep_draw(1198)
    r = check_case(1198, factor, rec, length_m=(800.0, 5000.0), ga=False, fine=False)
    assert r.dp_status == "ok" and r.dp_kwh < 1.8, r.dp_kwh
