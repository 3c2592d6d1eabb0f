"""Plots and terminal tables (matplotlib with the Agg backend; nothing interactive)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from netsim.foundation.io import save_figure  # noqa: E402,F401

REGIME_COLOURS = {"accelerate": "tab:red", "coast1": "tab:cyan", "cruise": "tab:green",
                  "coast": "tab:blue", "brake": "tab:purple", "stopped": "grey"}


def plot_profile(arrays: dict[str, np.ndarray], title: str, path: Path) -> None:
    """Speed and cumulative energy against distance, coloured by regime."""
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
    ax1.set_ylabel("speed [km/h]")
    ax1.legend(loc="lower center", ncol=5, fontsize=8)
    ax1.grid(alpha=0.3)
    ax1.set_title(title)
    ax2.set_ylabel("cumulative net energy [kWh]")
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


def plot_train_graph(days: dict, line, path: Path) -> None:
    """Time-distance diagram of each simulated service day (stations on the y axis)."""
    n = len(days)
    fig, axes = plt.subplots(n, 1, figsize=(14, 3.6 * n), squeeze=False)
    codes = [s.code for s in line.stations]
    chain = [s.chainage_m / 1000.0 for s in line.stations]
    for ax, (service, day) in zip(axes[:, 0], days.items()):
        ser = day.series
        if len(ser.get("time_s", [])):
            t = ser["time_s"] / 3600.0
            x = ser["chainage_m"] / 1000.0
            tr = ser["train"]
            order = np.lexsort((t, tr))
            t, x, tr, trk = t[order], x[order], tr[order], ser["track"][order]
            cut = np.flatnonzero(np.diff(tr)) + 1
            for ts, xs, ks in zip(np.split(t, cut), np.split(x, cut), np.split(trk, cut)):
                ax.plot(ts, xs, lw=0.7, color="tab:red" if ks[0] == 0 else "tab:blue")
        ax.set_yticks(chain, codes, fontsize=7)
        ax.set_ylabel("station")
        ax.set_xlim(4, 27)
        ax.grid(alpha=0.3)
        ax.set_title(f"{service}: {day.trips} trips (red eastbound, blue westbound)", fontsize=9)
    axes[-1, 0].set_xlabel("time of day [h]")
    save_figure(fig, path)


def plot_network(days: dict, line, out_dir: Path) -> list[str]:
    """Plots of a coupled run: train voltage along the line over the day (heat map),
    substation power, WESS state of charge. Returns the file names written."""
    written = []
    n = len(days)
    # voltage heat map: lowest train voltage per (5 min, 250 m) cell, per track
    fig, axes = plt.subplots(n, 1, figsize=(14, 3.4 * n), squeeze=False)
    length = max(s.chainage_m for s in line.stations)
    xb = np.arange(0.0, length + 250.0, 250.0)
    tb = np.arange(4 * 3600.0, 27 * 3600.0 + 300.0, 300.0)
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
        ax.set_title(f"{service}: lowest train voltage per 5 min x 250 m [V]", fontsize=9)
    if mesh is not None:
        fig.colorbar(mesh, ax=axes[:, 0].tolist(), label="train voltage [V]")
        axes[-1, 0].set_xlabel("time of day [h]")
        save_figure(fig, out_dir / "voltage_heatmap.png")
        written.append("voltage_heatmap.png")
    else:
        plt.close(fig)
    # substation power (1-minute means)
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
        for k in range(p.shape[1]):
            mean = np.bincount(inv, weights=p[:, k]) / np.bincount(inv)
            ax.plot(uniq / 60.0, mean / 1e6, lw=0.6)
        ax.set_ylabel("MW (1-min mean)")
        ax.set_title(f"{service}: power of each substation", fontsize=9)
        ax.grid(alpha=0.3)
    if any_sub:
        axes[-1, 0].set_xlabel("time of day [h]")
        save_figure(fig, out_dir / "substation_power.png")
        written.append("substation_power.png")
    else:
        plt.close(fig)
    # WESS state of charge
    socs = {s: d.supply_series.get("wess_soc") for s, d in days.items() if d.supply_series}
    socs = {s: v for s, v in socs.items() if v is not None and v.size}
    if socs:
        fig, axes = plt.subplots(len(socs), 1, figsize=(14, 3 * len(socs)), squeeze=False)
        for ax, (service, soc) in zip(axes[:, 0], socs.items()):
            t = days[service].supply_series["time_s"] / 3600.0
            for k in range(soc.shape[1]):
                ax.plot(t, soc[:, k], lw=0.7, label=f"WESS {k + 1}")
            ax.set_ylabel("state of charge")
            ax.set_ylim(0, 1)
            ax.legend(fontsize=7, loc="upper right")
            ax.set_title(f"{service}: WESS state of charge", fontsize=9)
        axes[-1, 0].set_xlabel("time of day [h]")
        save_figure(fig, out_dir / "wess_soc.png")
        written.append("wess_soc.png")
    return written
