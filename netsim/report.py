"""Plots and terminal tables (matplotlib with the Agg backend; nothing interactive)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REGIME_COLOURS = {"accelerate": "tab:red", "coast1": "tab:cyan", "cruise": "tab:green",
                  "coast": "tab:blue", "brake": "tab:purple", "stopped": "grey"}


def save_figure(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(".tmp-" + path.name)
    fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    tmp.replace(path)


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
