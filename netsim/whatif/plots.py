"""Comparison plots of a sweep: the key figures against the swept parameter, and the energy
ledger of each scenario as stacked bars (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from netsim.foundation.io import save_figure  # noqa: E402
from netsim.whatif.kpis import LEDGER_IN, LEDGER_OUT  # noqa: E402

#: figures drawn per study kind (those present in the rows)
KPI_PLOTS = {
    "headway": ("substation_energy_kwh", "substation_energy_kwh_per_train_km", "substation_peak_15min_kw",
                "energy_cost_usd_per_year", "receptivity", "regen_burnt_kwh", "min_train_voltage_v",
                "curtailed_traction_train_s", "mean_delay_s", "on_time_share", "signal_wait_train_s",
                "trips"),
    "wess": ("substation_energy_kwh", "substation_peak_15min_kw", "energy_cost_usd_per_year",
             "receptivity", "regen_burnt_kwh", "min_train_voltage_v", "mean_delay_s",
             "wess_loss_kwh"),
    "economics": ("net_benefit_usd_per_year", "predicted_net_benefit_usd_per_year",
                  "simulated_net_benefit_usd_per_year", "n_units", "total_benefit_usd_per_year",
                  "wess_cost_usd_per_year", "energy_saved_kwh_per_year",
                  "predicted_energy_saved_kwh_per_year", "simulated_energy_saved_kwh_per_year"),
}


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def plot_kpis(rows: list[dict[str, Any]], swept: Sequence[str], kind: str, path: Path) -> bool:
    """Small multiples: each key figure against the first swept parameter (one line per value
    of the second, if any; categorical x for design names). False if nothing to draw."""
    keys = KPI_PLOTS.get(kind, KPI_PLOTS["economics"])
    keys = [k for k in keys if any(_num(r.get(k)) == _num(r.get(k)) for r in rows)]
    if not keys or not rows:
        return False
    xs = [k for k in swept if any(r.get(k) is not None for r in rows)]
    x_key = xs[0] if xs else "scenario"
    group_key = xs[1] if len(xs) > 1 else None
    numeric = all(isinstance(r.get(x_key), (int, float)) for r in rows if r.get(x_key) is not None)
    ncol = min(3, len(keys))
    nrow = -(-len(keys) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.1 * nrow), squeeze=False)
    groups: dict[Any, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r.get(group_key) if group_key else None, []).append(r)
    # a headway study may sweep both headways and service scales: each its own x
    if kind == "headway" and len(xs) > 1:
        group_key = None
        groups = {k: [r for r in rows if r.get(k) is not None] for k in xs}
    for ax, k in zip(axes.ravel(), keys):
        for g, rs in groups.items():
            xk = g if (kind == "headway" and len(xs) > 1) else x_key
            pts = [(r.get(xk), _num(r.get(k))) for r in rs if r.get(xk) is not None]
            if not pts:
                continue
            if numeric:
                pts.sort(key=lambda p: p[0])
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-",
                        label=(f"{group_key} = {g:g}" if group_key else (xk if len(groups) > 1 else None)))
            else:
                ax.bar([str(p[0]) for p in pts], [p[1] for p in pts], color="tab:blue")
                ax.tick_params(axis="x", labelrotation=30, labelsize=7)
        ax.set_title(k, fontsize=9)
        ax.set_xlabel(x_key if not (kind == "headway" and len(xs) > 1) else " / ".join(xs), fontsize=8)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    for ax in axes.ravel()[len(keys):]:
        ax.set_visible(False)
    fig.tight_layout()
    save_figure(fig, path)
    return True


def plot_ledger(rows: list[dict[str, Any]], path: Path) -> bool:
    """Per scenario three stacked bars [kWh]: into the network (substations, regeneration
    reused, stored or returned, store discharge), out of it (delivered to the trains, line and
    substation losses, store charge; the two are equal when the ledger closes) and the
    regeneration burnt on board. False if no row has a network ledger."""
    have = [r for r in rows if _num(r.get("delivered_to_trains_kwh")) == _num(r.get("delivered_to_trains_kwh"))]
    if not have:
        return False
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(have) + 3), 4.4))
    x = np.arange(len(have))
    w = 0.27
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for off, keys, tag in ((-w, LEDGER_IN, "in"), (0.0, LEDGER_OUT, "out"), (w, ("regen_burnt_kwh",), "burnt")):
        bottom = np.zeros(len(have))
        for j, k in enumerate(keys):
            v = np.nan_to_num(np.array([_num(r.get(k)) for r in have]))
            if not v.any() and tag != "burnt":
                continue
            c = colours[(j + (5 if tag == "out" else 0)) % len(colours)] if tag != "burnt" else "black"
            ax.bar(x + off, v, w * 0.95, bottom=bottom, color=c, label=f"{tag}: {k.replace('_kwh', '')}")
            bottom += v
    ax.set_xticks(x, [r["scenario"] for r in have], rotation=20, fontsize=8)
    ax.set_ylabel("energy over the simulated days [kWh]")
    ax.set_title("network energy ledger per scenario (in | out | burnt on board)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(alpha=0.3, axis="y")
    save_figure(fig, path)
    return True
