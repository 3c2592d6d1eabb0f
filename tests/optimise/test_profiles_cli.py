"""``netsim optimise profile``: outputs and input errors."""

from __future__ import annotations

import json
import re

from netsim.cli import run


def test_optimise_profile_dp_outputs(tmp_path):
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC",
              "--to", "BWN", "--running-time-s", "160", "--regen-receptivity", "1", "--out", str(tmp_path)])
    assert rc == 0
    for f in ("profile.csv", "summary.json", "profile.png"):
        assert (tmp_path / f).exists()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] == "dp"
    assert s["resolution"]["step_m"] == 20.0 and s["resolution"]["dv_m_per_s"] == 0.1
    o = s["optimiser"]
    assert o["lambda_j_per_s"] > 0 and o["lambda_iterations"] >= 1
    assert "dp_energy_kwh" in o and "resimulated_energy_kwh" in o
    assert 159.5 <= s["running_time_s"] <= 160.0
    assert s["optimised_net_traction_energy_kwh"] < s["traction_energy_kwh"]


def test_optimise_profile_ga_outputs(tmp_path):
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC",
              "--to", "BWN", "--running-time-s", "160", "--method", "ga", "--out", str(tmp_path)])
    assert rc == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] == "ga"
    assert len(s["optimiser"]["best_per_generation"]) >= 1
    assert s["running_time_s"] <= 160.0


def test_optimise_profile_bad_input(tmp_path, capsys):
    base = ["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--out", str(tmp_path)]
    assert run(base + ["--running-time-s", "0"]) == 2
    assert run(base + ["--running-time-s", "300", "--regen-receptivity", "1.5"]) == 2
    assert run(base + ["--running-time-s", "300", "--from", "XXX"]) == 2
    err = capsys.readouterr().err
    assert "receptivity" in err and "XXX" in err


def test_running_time_shorter_than_flat_out_is_bad_input_before_optimising(tmp_path, capsys):
    """JAM-LYN flat-out takes 467.9 s: 330 s cannot be met. That is known before any
    optimisation, so it is bad input (exit 2) naming the flat-out time, and nothing is written
    (a late or unconverged optimisation is exit 1 with the best plan apart: see below)."""
    out = tmp_path / "out"
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM",
              "--to", "LYN", "--running-time-s", "330", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert re.search(r"flat-out\) run JAM-LYN, 46[78]\.\d s", err), err
    assert "--running-time-s" in err and "Traceback" not in err
    assert not out.exists()


def test_a_grid_too_large_for_memory_is_bad_input_before_allocating(tmp_path, capsys):
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM",
              "--to", "LYN", "--running-time-s", "600", "--dv-m-per-s", "1e-4", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "GiB" in err and "--dv-m-per-s" in err
    assert not any(tmp_path.iterdir())


def test_a_late_result_is_an_error(monkeypatch, tmp_path, capsys):
    """Whatever makes the kernel's run late (here: a fit forced to fail) is exit 1, never a
    result: the time check does not trust the optimiser."""
    import optimise.profiles.dp as dp
    real = dp.fit_plan_to_time

    def late_fit(kern, plan, T, lam, **kw):
        e, info = real(kern, plan, T, lam, **kw)
        slow = dp._scaled(e.plan, 0.8, None, kw["v_cap"])
        return kern(slow), info
    monkeypatch.setattr(dp, "fit_plan_to_time", late_fit)
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC",
              "--to", "BWN", "--running-time-s", "160", "--out", str(tmp_path)])
    assert rc == 1
    assert "late" in capsys.readouterr().err
    s = json.loads((tmp_path / "best_found_summary.json").read_text())
    assert s["status"] == "late" and s["running_time_s"] > 160.0 and s["best_found_not_a_result"]
    assert (tmp_path / "best_found_profile.csv").exists()
    assert not (tmp_path / "summary.json").exists() and not (tmp_path / "profile.csv").exists()
