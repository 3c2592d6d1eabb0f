"""Plots and terminal tables (matplotlib with the Agg backend; nothing interactive)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
import numpy as np  # noqa: E402

from netsim.foundation.io import save_figure  # noqa: E402,F401

REGIME_COLOURS = {"accelerate": "tab:red", "coast1": "tab:cyan", "cruise": "tab:green",
                  "coast": "tab:blue", "brake": "tab:purple", "stopped": "grey"}


def _hhmm(ax, hours: np.ndarray | list[float]) -> None:
    """Fit the x axis (hours of the service day) to the data, whole hours, hh:mm labels
    (hours past midnight of the service day run on: 25:10 is 01:10 the next morning)."""
    from matplotlib.ticker import FuncFormatter, MultipleLocator
    h = np.asarray(hours, float)
    h = h[np.isfinite(h)]
    if h.size:
        lo, hi = np.floor(h.min()), np.ceil(h.max())
        ax.set_xlim(lo, max(hi, lo + 1))
        step = 1 if hi - lo <= 12 else 2
        ax.xaxis.set_major_locator(MultipleLocator(step))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{int(x):02d}:{int(round(x % 1 * 60)):02d}"))


def plot_profile(arrays: dict[str, np.ndarray], title: str, path: Path,
                 limit: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Speed (with the speed limit, ``limit`` = (breakpoints [m], limits [m/s]) in path
    coordinates) and the gradient, and cumulative net energy against distance, coloured by
    regime."""
    x = arrays["position_m"] / 1000.0
    v = arrays["speed_m_per_s"] * 3.6
    e = arrays["energy_kwh"]
    reg = arrays["regime"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    seen = set()
    start = 0
    for i in range(1, len(x) + 1):
        if i == len(x) or reg[i] != reg[start]:
            r = reg[start]
            sl = slice(start, min(i + 1, len(x)))
            lab = r if r not in seen else None
            seen.add(r)
            c = REGIME_COLOURS.get(r, "black")
            ax1.plot(x[sl], v[sl], color=c, lw=2, label=lab)
            ax2.plot(x[sl], e[sl], color=c, lw=2)
            start = i
    if limit is not None and len(limit[0]):
        ls = np.append(np.asarray(limit[0], float), x[-1] * 1000.0 if len(x) else limit[0][-1])
        lv = np.append(np.asarray(limit[1], float), limit[1][-1]) * 3.6
        ax1.step(ls / 1000.0, lv, where="post", color="black", lw=1, ls="--", label="speed limit")
    ax1.set_ylabel("speed [km/h]")
    ax1.legend(loc="lower center", ncol=6, fontsize=8)
    ax1.grid(alpha=0.3)
    ax1.set_title(title)
    if "grade_permille" in arrays and len(x):
        axg = ax1.twinx()
        axg.plot(x, arrays["grade_permille"], color="0.55", lw=0.8, drawstyle="steps-post")
        axg.set_ylabel("gradient [per mille] (grey)", color="0.4")
        axg.tick_params(axis="y", colors="0.4")
    ax2.set_ylabel("cumulative net energy [kWh]\n(traction + auxiliary - regenerated)")
    ax2.set_xlabel("distance [km]")
    ax2.grid(alpha=0.3)
    save_figure(fig, path)


def table(rows: list[tuple[str, Any]], title: str = "") -> str:
    w = max(len(k) for k, _ in rows)
    out = [title] if title else []
    for k, v in rows:
        if isinstance(v, float):
            v = f"{v:,.2f}"
        out.append(f"  {k:<{w}}  {v}")
    return "\n".join(out)


def plot_train_graph(days: dict, line, path: Path, title: str = "") -> None:
    """Time-distance diagram of each simulated service day (stations on the y axis)."""
    n = len(days)
    fig, axes = plt.subplots(n, 1, figsize=(14, 3.6 * n), squeeze=False)
    codes = [s.code for s in line.stations]
    chain = [s.chainage_m / 1000.0 for s in line.stations]
    for ax, (service, day) in zip(axes[:, 0], days.items()):
        ser = day.series
        ax.set_xlim(4, 27)
        if len(ser.get("time_s", [])):
            t = ser["time_s"] / 3600.0
            x = ser["chainage_m"] / 1000.0
            tr = ser["train"]
            order = np.lexsort((t, tr))
            t, x, tr, trk = t[order], x[order], tr[order], ser["track"][order]
            cut = np.flatnonzero(np.diff(tr)) + 1
            # one collection per track colour, not one Line2D per train (a day has 200+)
            paths = {0: [], 1: []}
            for ts, xs, ks in zip(np.split(t, cut), np.split(x, cut), np.split(trk, cut)):
                paths[0 if ks[0] == 0 else 1].append(np.column_stack([ts, xs]))
            for k, colour in ((0, "tab:red"), (1, "tab:blue")):
                if paths[k]:
                    ax.add_collection(LineCollection(paths[k], lw=0.7, color=colour))
            ax.autoscale_view(scalex=False)
            _hhmm(ax, t)
        ax.set_yticks(chain, codes, fontsize=7)
        ax.set_ylabel("station")
        ax.grid(alpha=0.3)
        ax.set_title(f"{title + ', ' if title else ''}{service}: {day.trips} trips "
                     f"(red eastbound, blue westbound)", fontsize=9)
    axes[-1, 0].set_xlabel("time of the service day [hh:mm]")
    save_figure(fig, path)


def plot_network(days: dict, line, out_dir: Path, substation_names: list[str] | None = None,
                 wess_names: list[str] | None = None,
                 parts: tuple[str, ...] = ("voltage", "substation", "wess"),
                 heatmap_name: str = "voltage_heatmap.png", title: str = "") -> list[str]:
    """Plots of a coupled run (``parts``): train voltage along the line over the day (heat map,
    ``heatmap_name``), substation power (one named line per substation, gaps where no train
    runs), WESS state of charge (named stores). Returns the file names written."""
    written = []
    if "voltage" in parts:
        written += _plot_voltage_heatmap(days, line, out_dir / heatmap_name, title)
    if "substation" in parts:
        written += _plot_substation_power(days, out_dir, substation_names)
    if "wess" in parts:
        written += _plot_wess_soc(days, out_dir, wess_names)
    return written


def _plot_voltage_heatmap(days: dict, line, path: Path, title: str = "") -> list[str]:
    written = []
    n = len(days)
    # voltage heat map: lowest train voltage per (5 min, 250 m) cell, per track
    fig, axes = plt.subplots(n, 1, figsize=(14, 3.4 * n), squeeze=False)
    lo = min(0.0, min(s.chainage_m for s in line.stations))     # a route's chainage may be < 0
    length = max(s.chainage_m for s in line.stations)
    xb = np.arange(np.floor(lo / 250.0) * 250.0, length + 250.0, 250.0)
    times = [d.series["time_s"] for d in days.values() if len(d.series.get("time_s", []))]
    t_lo = np.floor(min(t.min() for t in times) / 3600.0) * 3600.0 if times else 4 * 3600.0
    t_hi = np.ceil(max(t.max() for t in times) / 3600.0) * 3600.0 if times else 27 * 3600.0
    tb = np.arange(t_lo, max(t_hi, t_lo + 3600.0) + 300.0, 300.0)
    mesh = None
    for ax, (service, day) in zip(axes[:, 0], days.items()):
        ser = day.series
        v = ser.get("voltage_v")
        if v is None or not len(v) or np.all(np.isnan(v)):
            continue
        ok = ~np.isnan(v)
        t, x, vv = ser["time_s"][ok], ser["chainage_m"][ok], v[ok]
        grid = np.full((len(xb) - 1, len(tb) - 1), np.nan)
        ix = np.clip(np.searchsorted(xb, x, side="right") - 1, 0, len(xb) - 2)
        it = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, len(tb) - 2)
        flat = ix * (len(tb) - 1) + it
        order = np.argsort(vv)[::-1]            # keep the lowest value written last
        g = grid.ravel()
        g[flat[order]] = vv[order]
        mesh = ax.pcolormesh(tb / 3600.0, xb / 1000.0, grid, cmap="RdYlGn", vmin=500, vmax=900,
                             shading="flat")
        ax.set_yticks([s.chainage_m / 1000.0 for s in line.stations], [s.code for s in line.stations],
                      fontsize=7)
        ax.set_title(f"{title + ', ' if title else ''}{service}: lowest train voltage per 5 min "
                     f"x 250 m [V]", fontsize=9)
        _hhmm(ax, tb / 3600.0)
    if mesh is not None:
        fig.colorbar(mesh, ax=axes[:, 0].tolist(), label="train voltage [V]")
        axes[-1, 0].set_xlabel("time of the service day [hh:mm]")
        save_figure(fig, path)
        written.append(path.name)
    else:
        plt.close(fig)
    return written


def _plot_substation_power(days: dict, out_dir: Path, substation_names) -> list[str]:
    """Substation power (1-minute means)."""
    written = []
    n = len(days)
    fig, axes = plt.subplots(n, 1, figsize=(14, 3.2 * n), squeeze=False)
    any_sub = False
    for ax, (service, day) in zip(axes[:, 0], days.items()):
        sup = day.supply_series or {}
        p = sup.get("substation_power_w")
        if p is None or not len(p):
            continue
        any_sub = True
        t = sup["time_s"]
        m = (t // 60).astype(int)
        uniq, inv = np.unique(m, return_inverse=True)
        # a gap (NaN) after every minute followed by a minute without a train, so idle
        # periods show as gaps, not as a line drawn across them
        gap = np.flatnonzero(np.diff(uniq) > 1) + 1
        hours = np.insert(uniq / 60.0, gap, np.nan)
        names = substation_names if substation_names and len(substation_names) == p.shape[1] \
            else [f"substation {k + 1}" for k in range(p.shape[1])]
        cmap = plt.get_cmap("tab20")
        for k in range(p.shape[1]):
            mean = np.bincount(inv, weights=p[:, k]) / np.bincount(inv)
            ax.plot(hours, np.insert(mean / 1e6, gap, np.nan), lw=0.7, color=cmap(k % 20),
                    label=names[k])
        ax.set_ylabel("power [MW] (1-min mean)")
        ax.set_title(f"{service}: power of each substation (gaps: no train running)", fontsize=9)
        ax.grid(alpha=0.3)
        _hhmm(ax, uniq / 60.0)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), ncol=1 + p.shape[1] // 14)
    if any_sub:
        axes[-1, 0].set_xlabel("time of the service day [hh:mm]")
        save_figure(fig, out_dir / "substation_power.png")
        written.append("substation_power.png")
    else:
        plt.close(fig)
    return written


def _plot_wess_soc(days: dict, out_dir: Path, wess_names) -> list[str]:
    """WESS state of charge."""
    written = []
    socs = {s: d.supply_series.get("wess_soc") for s, d in days.items() if d.supply_series}
    socs = {s: v for s, v in socs.items() if v is not None and v.size}
    if socs:
        fig, axes = plt.subplots(len(socs), 1, figsize=(14, 3 * len(socs)), squeeze=False)
        for ax, (service, soc) in zip(axes[:, 0], socs.items()):
            t = days[service].supply_series["time_s"] / 3600.0
            names = wess_names if wess_names and len(wess_names) == soc.shape[1] \
                else [f"WESS {k + 1}" for k in range(soc.shape[1])]
            for k in range(soc.shape[1]):
                ax.plot(t, soc[:, k], lw=0.7, label=names[k])
            ax.set_ylabel("state of charge [-]")
            ax.set_ylim(0, 1)
            ax.legend(fontsize=7, loc="upper right")
            ax.set_title(f"{service}: WESS state of charge", fontsize=9)
            _hhmm(ax, t)
        axes[-1, 0].set_xlabel("time of the service day [hh:mm]")
        save_figure(fig, out_dir / "wess_soc.png")
        written.append("wess_soc.png")
    return written


# ----------------------------------------------------------------------------- WESS

def plot_wess_net_benefit(path: Path, rows: list[dict[str, Any]], best_n: int | None) -> None:
    """Paper mode (Fig. 5.11): the best annual net benefit for each number of units [kUSD/yr],
    with the optimum starred (``best_n``; None when the number of units was forced)."""
    ok = [r for r in rows if r["net_benefit_usd_per_year"] is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    ax.plot([r["n_units"] for r in ok], [r["net_benefit_usd_per_year"] / 1e3 for r in ok],
            "o-", color="tab:blue", label="best net benefit for N units")
    if best_n:
        pk = next((r for r in ok if r["n_units"] == best_n), None)
        if pk:
            ax.plot([best_n], [pk["net_benefit_usd_per_year"] / 1e3], "*", ms=14, color="tab:red",
                    label=f"optimum: {best_n} units")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("number of WESS units")
    ax.set_ylabel("annual net benefit [k USD/yr]")
    ax.set_xticks([r["n_units"] for r in rows])
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)


def plot_wess_dispatch(path: Path, inp, res, window_h: tuple[float, float] = (7.0, 9.0)) -> None:
    """Network mode. Top: per candidate and day, the burnt regeneration it could reach (alone)
    and what the chosen store captures [kWh/day]. Bottom: the chosen stores' SoC [kWh] over a
    morning window. ``inp``/``res``: ``optimise.wess.network`` NetworkInputs / NetworkResult."""
    days = inp.days
    names = [c.name for c in inp.candidates]
    fig, axes = plt.subplots(2, len(days), figsize=(6.4 * len(days), 7.0), dpi=100, squeeze=False)
    for j, d in enumerate(days):
        ax = axes[0, j]
        reach = np.bincount(d.ch_site, weights=d.ch_cap_kwh, minlength=len(names))
        got = {s.name: s.captured_kwh_per_day.get(d.day_type, 0.0) for s in res.sites}
        x = np.arange(len(names))
        ax.bar(x - 0.2, reach, 0.4, color="0.75", label="burnt within reach (each site alone)")
        ax.bar(x + 0.2, [got.get(n, 0.0) for n in names], 0.4, color="tab:green",
               label="captured by the chosen store")
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel("regeneration [kWh/day]")
        ax.set_title(f"{d.day_type}: {d.burnt_kwh_per_step.sum():,.0f} kWh burnt without WESS")
        ax.legend(fontsize=8)
        ax = axes[1, j]
        hours = (d.t0_s + np.arange(d.n_steps + 1) * d.step_s) / 3600.0
        sel = (hours >= window_h[0]) & (hours <= window_h[1])
        for name, soc in res.soc_series[d.day_type].items():
            ax.step(hours[sel], soc[sel], where="post", lw=0.9, label=name)
        ax.set_xlabel("time of day [h]")
        ax.set_ylabel("state of charge [kWh]")
        ax.set_title(f"SoC of the chosen stores, {window_h[0]:g}-{window_h[1]:g} h "
                     f"({d.step_s:g} s steps)")
        if res.soc_series[d.day_type]:
            ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    save_figure(fig, path)
