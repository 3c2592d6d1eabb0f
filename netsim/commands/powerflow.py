"""``netsim powerflow NETWORK --trains TRAINS.csv --out DIR``: one snapshot load flow.

TRAINS.csv columns: ``train_id, track, chainage_m, power_w`` (power at the shoe [W],
auxiliaries included: + traction drawn, - regeneration offered), and optionally ``rating_w``
(each train's full power [W], on which its current limiter acts; a run's failure snapshot has it).  Writes
``DIR/nodes.csv`` (``node, kind, track, chainage_m, voltage_v, current_a, power_w``) and
``DIR/summary.json``, and prints a short table.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from pathlib import Path

import numpy as np

from netsim.foundation.io import OutputFolder, write_json, write_text
from netsim.foundation.errors import ConvergenceError, EnergyBalanceError, InputError
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import check_tick_s, read_text

TRAIN_COLUMNS = ("train_id", "track", "chainage_m", "power_w")
#: a snapshot whose Kirchhoff, power-balance or loss checks miss by more than this is an error
SNAPSHOT_RTOL = 1e-6
OPTIONAL_COLUMNS = ("rating_w",)     # each train's full power [W] (a run's failure snapshot)
NODE_COLUMNS = ("node", "kind", "track", "chainage_m", "voltage_v", "current_a", "power_w")


def register(sub) -> None:
    p = sub.add_parser("powerflow", help="solve one snapshot of the DC traction network")
    p.add_argument("network", help="network YAML (path, or a name in data/networks/)")
    p.add_argument("--trains", required=True, help="CSV: train_id, track, chainage_m, power_w")
    p.add_argument("--wess", default=None, help="YAML of WESS that replace/add to the network's")
    p.add_argument("--dt-s", "--dt", dest="dt_s", type=float, default=1.0,
                   help="tick [s] over which WESS energy limits apply (default 1; --dt is an old "
                        "spelling)")
    p.add_argument("--out", default="out/powerflow",
                   help="output folder (replaced in one step; refused if it holds files netsim "
                        "did not write)")
    p.set_defaults(func=_run)


def read_trains(path: str | Path, *, tracks: int, line_start_m: float, line_end_m: float):
    """Read and validate TRAINS.csv; every problem names the file, row and column."""
    path = Path(path)
    text = read_text(path, "trains CSV")
    rows = list(csv.reader(text.splitlines()))
    if not rows or not any(c.strip() for c in rows[0]):
        raise InputError("empty file: expected a header " + ", ".join(TRAIN_COLUMNS), file=path)
    header = [c.strip() for c in rows[0]]
    for col in TRAIN_COLUMNS:
        if col not in header:
            raise InputError(f"missing column {col!r} (expected {', '.join(TRAIN_COLUMNS)})",
                             file=path, where="header")
    extra = [c for c in header if c not in TRAIN_COLUMNS + OPTIONAL_COLUMNS]
    if extra:
        raise InputError(f"unknown column {extra[0]!r} (expected {', '.join(TRAIN_COLUMNS)})",
                         file=path, where="header")
    if len(set(header)) != len(header):
        raise InputError("a column appears twice", file=path, where="header")
    idx = {c: header.index(c) for c in TRAIN_COLUMNS}
    ids: list[str] = []
    track, x, p, rating = [], [], [], []
    seen_ids: dict[str, int] = {}
    seen_pos: dict[tuple[int, float], int] = {}
    for k, row in enumerate(rows[1:], start=1):
        if not any(c.strip() for c in row):
            continue
        where = f"row {k} (line {k + 1})"
        if len(row) != len(header):
            raise InputError(f"has {len(row)} fields, the header has {len(header)}", file=path,
                             where=where)
        tid = row[idx["train_id"]].strip()
        if not tid:
            raise InputError("empty train_id", file=path, where=f"{where}, column train_id")
        if tid in seen_ids:
            raise InputError(f"train_id {tid!r} repeats row {seen_ids[tid]}", file=path,
                             where=f"{where}, column train_id")
        seen_ids[tid] = k
        raw = row[idx["track"]].strip()
        try:
            t = int(raw)
        except ValueError:
            raise InputError(f"track {raw!r} is not an integer", file=path,
                             where=f"{where}, column track") from None
        if not 0 <= t < tracks:
            raise InputError(f"track {t} is not in 0..{tracks - 1}", file=path,
                             where=f"{where}, column track")
        vals = {}
        for col in ("chainage_m", "power_w") + tuple(c for c in OPTIONAL_COLUMNS if c in header):
            raw = row[header.index(col)].strip()
            try:
                val = float(raw)
            except ValueError:
                raise InputError(f"{raw!r} is not a number", file=path,
                                 where=f"{where}, column {col}") from None
            if not math.isfinite(val):
                raise InputError(f"{raw!r} is not a finite number", file=path,
                                 where=f"{where}, column {col}")
            vals[col] = val
        c = vals["chainage_m"]
        if not line_start_m <= c <= line_end_m:
            raise InputError(f"chainage_m {c} is outside the line [{line_start_m}, "
                             f"{line_end_m}]", file=path, where=f"{where}, column chainage_m")
        if (t, c) in seen_pos:
            raise InputError(f"train at the same track and chainage as row {seen_pos[(t, c)]}",
                             file=path, where=f"{where}, column chainage_m")
        seen_pos[(t, c)] = k
        ids.append(tid)
        track.append(t)
        x.append(c)
        p.append(vals["power_w"])
        rating.append(vals.get("rating_w"))
    rating_w = np.array(rating, float) if "rating_w" in header else None
    return ids, np.array(track, np.int64), np.array(x, float), np.array(p, float), rating_w


def _write_nodes_csv(path: Path, records) -> None:
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=NODE_COLUMNS)
    w.writeheader()
    for r in records:
        w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text(path, buf.getvalue())


def _run(args) -> int:
    import power

    folder = OutputFolder.check(args.out, command="netsim powerflow")
    check_tick_s(args.dt_s, "--dt-s")
    net_path = resolve_data_file(args.network, "networks")
    wess_path = resolve_data_file(args.wess, "wess") if args.wess else None
    cfg = power.load_network_with_wess(net_path, wess_path)
    ids, track, x, p, rating_w = read_trains(args.trains, tracks=cfg.tracks,
                                             line_start_m=cfg.line_start_m, line_end_m=cfg.line_end_m)
    net = power.build_network(cfg)
    try:
        res = net.solve(track, x, p, net.initial_state(), dt_s=args.dt_s, rating_w=rating_w)
    except ConvergenceError as e:          # exit 1, nothing written, the solver's diagnosis
        print(f"netsim powerflow: no solution: {e}", file=sys.stderr)
        return 1
    inv = power.check_invariants(res)
    if not inv.ok(SNAPSHOT_RTOL):
        raise EnergyBalanceError(f"the solved snapshot fails its own checks (rtol {SNAPSHOT_RTOL:g}): "
                                 f"KCL {inv.kcl_rel:.2e}, power balance {inv.balance_rel:.2e}, "
                                 f"line loss {inv.line_loss_rel_error:.2e}"
                                 + (f"; {'; '.join(inv.violations)}" if inv.violations else ""))
    summary = res.summary()
    summary["kcl_max_a"] = inv.kcl_max_a
    summary["balance_rel"] = inv.balance_rel
    summary["network_file"] = str(net_path)
    summary["trains_file"] = str(args.trains)
    with folder.writing() as tmp:
        _write_nodes_csv(tmp / "nodes.csv", res.node_records(ids))
        write_json(tmp / "summary.json", summary)
    out = folder.path
    _print_table(net, res, ids)
    print(f"wrote {out / 'nodes.csv'} and {out / 'summary.json'}")
    return 0


def _print_table(net, res, ids) -> None:
    print(f"network {net.name}: {res.n_trains} trains, converged in {res.iterations} iterations")
    print(f"{'substation':<20} {'V bus':>8} {'I [A]':>9} {'P [kW]':>9}")
    for k, name in enumerate(net.sub_names):
        print(f"{name:<20} {res.substation_voltage_v[k]:8.1f} {res.substation_current_a[k]:9.1f} "
              f"{res.substation_power_w[k] / 1e3:9.1f}")
    if res.n_trains:
        print(f"{'train':<12} {'trk':>3} {'chainage':>9} {'V':>7} {'asked kW':>9} "
              f"{'got kW':>9} {'burnt kW':>9}")
        for k in range(res.n_trains):
            print(f"{ids[k]:<12} {int(res.track[k]):3d} {res.chainage_m[k]:9.1f} "
                  f"{res.train_voltage_v[k]:7.1f} {res.requested_w[k] / 1e3:9.1f} "
                  f"{res.granted_power_w[k] / 1e3:9.1f} {res.burnt_w[k] / 1e3:9.1f}")
    for k, name in enumerate(net.wess_names):
        print(f"{name}: {res.wess_power_w[k] / 1e3:.1f} kW, SoC {res.soc_before[k]:.4f} -> "
              f"{res.soc[k]:.4f}")
    L = res.terms()           # the snapshot's ledger (power.ledger.LedgerTerms)
    print(f"line loss {L.line_loss_w / 1e3:.1f} kW, substation loss "
          f"{L.substation_loss_w / 1e3:.1f} kW, regen reused {L.regen_reused_w / 1e3:.1f} kW, "
          f"to WESS {L.regen_to_wess_w / 1e3:.1f} kW, returned {L.regen_returned_w / 1e3:.1f} kW, "
          f"burnt {L.regen_burnt_w / 1e3:.1f} kW, balance error {L.balance_error_w:.3g} W")
