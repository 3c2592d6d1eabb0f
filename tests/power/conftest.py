"""Small networks for the power tests, built from plain dicts through the schema."""

from __future__ import annotations

import pytest

from power import NetworkConfig, build_network

BACKENDS = ["numba", "numpy"]


def make_cfg(subs, *, tracks=1, line=(0.0, 4000.0), third=0.014, ret=0.0075, wess=(),
             limits=(900.0, 600.0, 500.0), cross_bonded=False, tph=(), loss=None, feeder=0.0):
    """``subs``: (chainage_m, E [V], R [Ohm], reversible) tuples; ``tph``: chainages of
    track-paralleling huts; ``loss`` / ``feeder`` [Ohm]: every substation's loss resistance
    (None: all of R) and feeder resistance."""
    return NetworkConfig.model_validate({
        "schema_version": 1, "name": "test", "nominal_voltage_v": 750.0,
        "line_start_m": line[0], "line_end_m": line[1], "tracks": tracks,
        "conductors": {"third_rail_ohm_per_km": third, "return_ohm_per_km": ret,
                       "return_cross_bonded": cross_bonded},
        "train_limits": {"max_voltage_v": limits[0], "current_limit_start_v": limits[1],
                         "min_voltage_v": limits[2]},
        "substations": [{"name": f"S{k}", "chainage_m": x, "no_load_voltage_v": e,
                         "source_resistance_ohm": r, "reversible": rev,
                         "loss_resistance_ohm": loss, "feeder_resistance_ohm": feeder}
                        for k, (x, e, r, rev) in enumerate(subs)],
        "wess": [dict(w) for w in wess],
        "track_paralleling_huts": [{"name": f"T{k}", "chainage_m": x} for k, x in enumerate(tph)],
    })


def wess_dict(name="W", chainage_m=2000.0, energy_kwh=10.0, power_kw=1000.0, eta_c=0.9,
              eta_d=0.8, soc_min=0.2, soc_max=0.8, soc_initial=0.5, vc=860.0, vd=780.0):
    return {"name": name, "chainage_m": chainage_m, "energy_kwh": energy_kwh,
            "power_kw": power_kw, "charge_efficiency": eta_c, "discharge_efficiency": eta_d,
            "soc_min": soc_min, "soc_max": soc_max, "soc_initial": soc_initial,
            "charge_threshold_v": vc, "discharge_threshold_v": vd}


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def net_of(cfg, backend):
    return build_network(cfg, backend=backend)


def babylon_recorded():
    """The bundled Babylon network with the supply model its recorded weekday snapshots
    (the stress and clamp cases) were taken on: return 0.0075 Ohm/km per track, not
    cross-bonded, all of the regulation lossy, no feeders. Those cases pin hard active-set
    situations of that network; the present file is tested by the other tests."""
    from power import load_network
    cfg = load_network("data/networks/babylon.yaml")
    cond = cfg.conductors.model_copy(update={"return_ohm_per_km": 0.0075,
                                             "return_cross_bonded": False})
    subs = [s.model_copy(update={"loss_resistance_ohm": None, "feeder_resistance_ohm": 0.0})
            for s in cfg.substations]
    return cfg.model_copy(update={"conductors": cond, "substations": subs})
