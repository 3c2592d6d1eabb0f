"""The bundled segments and profiles the kernel's fidelity tests run over (issue #13).

Every station pair of every bundled line, in both directions, with every bundled vehicle
where it runs (the M7 on the Babylon lines and Jamaica - East New York at both load levels;
Kim & Chien's 6-car on their three alignments), and the bundled DP plans of ``data/plans``."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path as FsPath

from netsim.line import load_line
from netsim.vehicle import load_vehicle, train_params

ROOT = FsPath(__file__).resolve().parents[2]
M7_LINES = ("babylon", "babylon_allen2022", "jamaica_eny")
KC_ALIGNMENTS = ("level", "convex", "concave")


@lru_cache(maxsize=None)
def vehicle(name: str, load: str):
    return train_params(load_vehicle(ROOT / "data" / "vehicles" / f"{name}.yaml"), load)


@lru_cache(maxsize=None)
def line(name: str):
    return load_line(ROOT / "data" / "lines" / f"{name}.yaml")


def segments(loads=("peak", "offpeak")):
    """(id, train params, path) of every bundled segment."""
    out = []
    for ln in M7_LINES:
        codes = [s.code for s in line(ln).stations]
        pairs = list(zip(codes, codes[1:])) + [(b, a) for a, b in zip(codes, codes[1:])]
        for a, b in pairs:
            for load in loads:
                out.append((f"{ln}:{a}-{b}:{load}", ("m7_10car", load), (ln, a, b)))
    for al in KC_ALIGNMENTS:
        out.append((f"kim_chien_{al}:A-B", ("kim_chien_6car", "peak"), (f"kim_chien_{al}", "A", "B")))
    return out


def resolve(veh, seg):
    return vehicle(*veh), line(seg[0]).path(seg[1], seg[2])


def bundled_plans():
    """(file name, load, origin, destination, plan dict) of every plan in data/plans."""
    out = []
    for f in sorted((ROOT / "data" / "plans").glob("*.json")):
        d = json.loads(f.read_text())
        k = d["key"]
        out.append((f.name, k["load"], k["origin"], k["destination"], d["plan"]))
    return out
