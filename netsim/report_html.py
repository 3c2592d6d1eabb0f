"""Self-contained HTML reports: one file, plots embedded as base64 PNG, no scripts, no links.

- :func:`write_run_report`: ``report.html`` of one ``netsim run`` (inputs, the day table, the
  energy ledger, speed-distance of selected trains, the train graph, the voltage heat map,
  substation power, WESS state of charge where there are stores).
- :func:`write_sweep_report`: ``report.html`` of a what-if study (inputs, the summary table of
  every scenario, the comparison plots, the ledger).

Each is written atomically (a temporary file renamed).
"""

from __future__ import annotations

import base64
import html
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

STYLE = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:12px;margin:.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
th{background:#f2f2f2}td.k,th.k{text-align:left}
img{max-width:100%;border:1px solid #eee;margin:.4em 0}
.scroll{overflow-x:auto}
"""


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return ""
        if v.is_integer():
            return f"{v:,.0f}"
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-2):
            return f"{v:.4g}" if abs(v) < 1e-2 else f"{v:,.0f}"
        return f"{v:,.3f}".rstrip("0").rstrip(".") if abs(v) < 1000 else f"{v:,.1f}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def kv_table(items: dict[str, Any]) -> str:
    rows = "".join(f"<tr><th class=k>{html.escape(str(k))}</th><td class=k>{html.escape(_fmt(v))}</td></tr>"
                   for k, v in items.items())
    return f"<table class=inputs>{rows}</table>"


def rows_table(rows: Sequence[dict[str, Any]], cls: str = "summary",
               columns: Sequence[str] | None = None) -> str:
    cols: list[str] = list(columns) if columns else []
    if not columns:
        for r in rows:
            cols += [c for c in r if c not in cols]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>"
                   for r in rows)
    return f"<div class=scroll><table class={cls}><tr>{head}</tr>{body}</table></div>"


def image(path: Path, alt: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def page(title: str, sections: Iterable[tuple[str, str]]) -> str:
    body = "".join(f"<h2>{html.escape(h)}</h2>\n{content}\n" for h, content in sections)
    return (f"<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>\n{body}</body></html>\n")


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".html")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


# ------------------------------------------------------------------ sweeps

def write_sweep_report(path: Path, kind: str, inputs: dict[str, Any], rows: list[dict[str, Any]],
                       images: Sequence[Path]) -> None:
    """A what-if study's report (see the module docstring)."""
    secs = [("Inputs", kv_table(inputs)),
            ("Scenarios (one row each; units in the column names)", rows_table(rows))]
    for p in images:
        secs.append((p.stem.replace("_", " "), image(p, p.stem)))
    ledger_cols = ["scenario", "substation_energy_kwh", "delivered_to_trains_kwh", "line_loss_kwh",
                   "substation_loss_kwh", "regen_offered_kwh", "regen_reused_by_trains_kwh",
                   "regen_to_wess_kwh", "regen_burnt_kwh", "wess_loss_kwh", "energy_balance_max_error"]
    if rows and "delivered_to_trains_kwh" in rows[0]:
        secs.append(("Energy ledger per scenario [kWh over the simulated days]",
                     rows_table(rows, "ledger", ledger_cols)))
    _write(path, page(f"netsim what-if: {kind}", secs))


# ------------------------------------------------------------------ one run

LEDGER_KEYS = ("traction_energy_kwh", "regenerated_energy_kwh", "auxiliary_energy_kwh",
               "net_energy_kwh", "substation_energy_kwh", "delivered_to_trains_kwh",
               "line_loss_kwh", "substation_loss_kwh", "regen_offered_kwh",
               "regen_reused_by_trains_kwh", "regen_to_wess_kwh", "regen_burnt_kwh",
               "wess_charge_kwh", "wess_discharge_kwh", "wess_loss_kwh", "energy_check_error")
DAY_KEYS = ("trips", "train_km", "mean_delay_s", "max_delay_s", "receptivity",
            "min_train_voltage_v", "max_train_voltage_v", "network_resteps")


def selected_trips(days: dict) -> list[tuple[str, str]]:
    """(service, trip_id): per day the first trip of each direction and the latest-arriving."""
    out = []
    for s, d in days.items():
        seen = set()
        for r in d.trip_rows:
            if r["direction"] not in seen:
                seen.add(r["direction"])
                out.append((s, r["trip_id"]))
        late = [r for r in d.trip_rows if r.get("final_delay_s") is not None]
        if late:
            worst = max(late, key=lambda r: r["final_delay_s"])
            if (s, worst["trip_id"]) not in out:
                out.append((s, worst["trip_id"]))
    return out


def plot_speed_distance(days: dict, path: Path) -> bool:
    """Speed against chainage of :func:`selected_trips` (False without a train series)."""
    import numpy as np

    from netsim.report import plt, save_figure
    picks = selected_trips(days)
    fig, ax = plt.subplots(figsize=(12, 4.2))
    drawn = False
    for s, tid in picks:
        d = days[s]
        ser = d.series or {}
        if not len(ser.get("time_s", [])) or tid not in d.trip_ids:
            continue
        k = d.trip_ids.index(tid)
        m = np.asarray(ser["train"]) == k
        ax.plot(np.asarray(ser["chainage_m"])[m] / 1000.0, np.asarray(ser["speed_m_per_s"])[m] * 3.6,
                lw=0.8, label=f"{s} {tid}")
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    ax.set_xlabel("chainage [km]")
    ax.set_ylabel("speed [km/h]")
    ax.set_title("speed-distance of selected trains (first of each direction, latest arrival)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, path)
    return True


def write_run_report(res, out: Path, files: Sequence[str] | None = None) -> list[str]:
    """``out/report.html`` of a ``RunResult`` whose plots are already in ``out`` (``files``:
    the run's files, so that a stale plot of an earlier run is not shown); returns the names
    written (``speed_distance.png`` if there is a train series, ``report.html``)."""
    out = Path(out)
    written = []
    cfg = res.config
    place = ({"line": res.line.name} if getattr(res, "railway", None) is None else
             {"railway": res.railway.name, "railway supply": cfg.railway_supply})
    inputs = {"timetable": cfg.timetable, **place, "vehicle (default)": cfg.vehicle,
              "service days": ", ".join(res.days), "supply": cfg.supply, "network": cfg.network,
              "wess": cfg.wess, "tariff": cfg.tariff, "tick [s]": cfg.tick_s, "plans": cfg.plans}
    days = [{"service day": s, **{k: d.summary.get(k) for k in DAY_KEYS}} for s, d in res.days.items()]
    annual = {k: v for k, v in res.annual.items() if isinstance(v, (int, float))}
    ledger = [{"term": k, **{s: d.summary.get(k) for s, d in res.days.items()},
               "year": res.annual.get(k)} for k in LEDGER_KEYS
              if any(d.summary.get(k) is not None for d in res.days.values())]
    secs = [("Inputs", kv_table(inputs)), ("Service days", rows_table(days, "summary")),
            ("Year (annualised)", kv_table({"year": res.annual.get("year"), **annual}))]
    tar = res.annual.get("tariff")
    if tar:
        secs.append(("Cost", kv_table({k: v for k, v in tar.items() if not isinstance(v, (dict, list))})))
    secs.append(("Energy ledger [kWh]", rows_table(ledger, "ledger")))
    if plot_speed_distance(res.days, out / "speed_distance.png"):
        secs.append(("Speed-distance", image(out / "speed_distance.png", "speed-distance")))
        written.append("speed_distance.png")
    per_route = [(f, f"{t}, route {f[len(p):-4]}") for p, t in (("train_graph_", "Train graph"),
                                                              ("voltage_heatmap_", "Voltage heat map"))
                 for f in (files or []) if f.startswith(p)]
    for name, title in (("train_graph.png", "Train graph"), *per_route,
                        ("voltage_heatmap.png", "Voltage heat map"),
                        ("substation_power.png", "Substation power"),
                        ("wess_soc.png", "WESS state of charge")):
        if (out / name).exists() and (files is None or name in files):
            secs.append((title, image(out / name, title)))
    _write(out / "report.html", page(f"netsim run: {Path(str(cfg.timetable)).name}", secs))
    return written + ["report.html"]
