"""Optimised plans: export, JSON round trip, cache keys, disk cache, kernel follows the plan."""

from __future__ import annotations

import dataclasses
import json

import pytest

from netsim.driving import run_profile
from netsim.line import load_line
from netsim.foundation.paths import bundled_file
from netsim.tps import DrivingPlan, PlanCommand
from netsim.vehicle import load_vehicle, train_params
from optimise.profiles.plans import (PlanCache, get_plan, plan_from_dict, plan_key, plan_to_dict,
                                     train_hash)


@pytest.fixture(scope="module")
def seg():
    line = load_line(bundled_file("lines", "babylon.yaml"))
    tp = train_params(load_vehicle(bundled_file("vehicles", "m7_10car.yaml")), "peak")
    return line, line.path("RVC", "BWN"), tp


def test_plan_json_round_trip():
    p = DrivingPlan(33.0, regen=True, label="x", commands=(PlanCommand(0.0, "power", 25.0),
                                                          PlanCommand(900.5, "coast")))
    d = json.loads(json.dumps(plan_to_dict(p)))
    assert plan_from_dict(d) == p
    q = DrivingPlan()                       # infinite target speed -> null -> inf
    assert plan_from_dict(json.loads(json.dumps(plan_to_dict(q)))) == q


def test_cache_key_rounding_and_train_hash(seg):
    line, path, tp = seg
    assert plan_key(line.name, path, tp, 160.04, 1.0) == plan_key(line.name, path, tp, 159.96, 1.0)
    assert plan_key(line.name, path, tp, 160.0, 1.0) != plan_key(line.name, path, tp, 160.2, 1.0)
    assert plan_key(line.name, path, tp, 160.0, 1.0) != plan_key(line.name, path, tp, 160.0, 0.5)
    heavier = dataclasses.replace(tp, mass_kg=tp.mass_kg + 1.0)
    assert train_hash(heavier) != train_hash(tp)
    assert plan_key(line.name, path, heavier, 160.0, 1.0) != plan_key(line.name, path, tp, 160.0, 1.0)
    back = line.path("BWN", "RVC")
    assert plan_key(line.name, back, tp, 160.0, 1.0) != plan_key(line.name, path, tp, 160.0, 1.0)


def test_cache_memory_and_disk(seg, tmp_path):
    line, path, tp = seg
    c = PlanCache(tmp_path)
    e1 = c.get(line.name, path, tp, 160.0, 1.0)
    assert c.misses == 1 and len(list(tmp_path.glob("*.json"))) == 1
    e2 = c.get(line.name, path, tp, 160.03, 1.0)
    assert e2 is e1 and c.hits == 1
    c2 = PlanCache(tmp_path)                # a new process: read from disk, no optimisation
    e3 = c2.get(line.name, path, tp, 160.0, 1.0)
    assert c2.misses == 0 and e3.plan == e1.plan
    # the kernel following the cached plan reproduces the optimised run
    r = run_profile(tp, path, e3.plan, record=False)
    assert r.running_time_s == pytest.approx(e1.running_time_s, abs=1e-6)
    assert 159.5 <= r.running_time_s <= 160.0
    assert any(cmd.mode == "coast" for cmd in e3.plan.commands)


def test_get_plan_flat_out_when_too_short(seg):
    line, path, tp = seg
    plan = get_plan(line, path, tp, 60.0, 0.0, cache=PlanCache())
    assert plan.commands == () and plan.regen is False
