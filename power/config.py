"""Schema and loaders of the DC traction network files (``data/networks/*.yaml``).

Every field carries its unit in its name; unknown keys and impossible values are
rejected with the field path (see :mod:`netsim.foundation.schema`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from netsim.foundation.errors import InputError
from netsim.foundation.schema import Strict, load_model

SCHEMA_VERSION = 1


class SubstationConfig(Strict):
    """A rectifier substation.

    Regulation curve (DC side): ``V_out = E - R_s I`` with ``E = no_load_voltage_v`` and
    ``R_s = source_resistance_ohm`` (the slope of the rectifier's regulation, AC supply and
    transformer included). Losses: only ``loss_resistance_ohm`` (``R_loss <= R_s``) of it
    dissipates, ``R_loss I^2``; the rest of the regulation (a diode rectifier's
    commutation reactance) drops voltage without losing energy. ``None``: all of ``R_s``
    is loss (the older model). ``feeder_resistance_ohm``: the cable between the
    rectifier and its busbar (positive and negative feeders together), in series.
    """

    name: str = Field(min_length=1)
    chainage_m: float
    no_load_voltage_v: float = Field(gt=0)
    source_resistance_ohm: float = Field(gt=0)
    loss_resistance_ohm: float | None = Field(default=None, ge=0)
    feeder_resistance_ohm: float = Field(default=0.0, ge=0)
    # a diode rectifier cannot take power back; a reversible (inverting) one can
    reversible: bool = False

    @model_validator(mode="after")
    def _loss_within_regulation(self) -> "SubstationConfig":
        if self.loss_resistance_ohm is not None and \
                self.loss_resistance_ohm > self.source_resistance_ohm:
            raise ValueError(f"loss_resistance_ohm ({self.loss_resistance_ohm}) cannot exceed "
                             f"source_resistance_ohm ({self.source_resistance_ohm}): the loss "
                             "is part of the regulation")
        return self

    @property
    def loss_ohm(self) -> float:
        """The dissipating part of the source resistance [Ohm]."""
        return self.source_resistance_ohm if self.loss_resistance_ohm is None \
            else self.loss_resistance_ohm


class TphConfig(Strict):
    """A track-paralleling hut: the conductor rails of all tracks (and their returns) tied
    together at ``chainage_m``, with no source."""

    name: str = Field(min_length=1)
    chainage_m: float


class ConductorConfig(Strict):
    """Resistances per km of ONE track: its conductor (third) rail and its return (running)
    rails. ``return_cross_bonded``: the running rails of all tracks are bonded together
    along the line (one common return of ``return_ohm_per_km / tracks``); false: each
    track's return carries only its own trains' current (joined only at busbars)."""

    third_rail_ohm_per_km: float = Field(gt=0)
    return_ohm_per_km: float = Field(ge=0)
    return_cross_bonded: bool = False


class TrainLimitsConfig(Strict):
    """Voltage limits at a train's shoe [V] (EN 50163 style)."""

    max_voltage_v: float = Field(gt=0)           # regeneration is clamped here
    current_limit_start_v: float = Field(gt=0)   # traction power starts to fall below this
    min_voltage_v: float = Field(gt=0)           # traction power is zero at and below this

    @model_validator(mode="after")
    def _ordered(self) -> "TrainLimitsConfig":
        if not self.min_voltage_v < self.current_limit_start_v < self.max_voltage_v:
            raise ValueError("need min_voltage_v < current_limit_start_v < max_voltage_v, got "
                             f"{self.min_voltage_v} / {self.current_limit_start_v} / "
                             f"{self.max_voltage_v}")
        return self


class WessConfig(Strict):
    """A wayside energy storage system connected to every track at ``chainage_m``."""

    name: str = Field(min_length=1)
    chainage_m: float
    energy_kwh: float = Field(gt=0)
    power_kw: float = Field(gt=0)
    charge_efficiency: float = Field(gt=0, le=1)
    discharge_efficiency: float = Field(gt=0, le=1)
    soc_min: float = Field(ge=0, lt=1)
    soc_max: float = Field(gt=0, le=1)
    soc_initial: float = Field(ge=0, le=1)
    charge_threshold_v: float = Field(gt=0)
    discharge_threshold_v: float = Field(gt=0)
    # true: thresholds need not lie around the substations' no-load voltage (a store that charges
    # from the substations or discharges into an unloaded line is then intended)
    thresholds_override: bool = False

    @model_validator(mode="after")
    def _consistent(self) -> "WessConfig":
        if not self.soc_min < self.soc_max:
            raise ValueError(f"need soc_min < soc_max, got {self.soc_min} / {self.soc_max}")
        if not self.soc_min <= self.soc_initial <= self.soc_max:
            raise ValueError(f"soc_initial {self.soc_initial} is outside "
                             f"[soc_min, soc_max] = [{self.soc_min}, {self.soc_max}]")
        if not self.discharge_threshold_v < self.charge_threshold_v:
            raise ValueError("need discharge_threshold_v < charge_threshold_v, got "
                             f"{self.discharge_threshold_v} / {self.charge_threshold_v}")
        return self


class NetworkConfig(Strict):
    """A DC traction power network along one line of ``tracks`` parallel tracks."""

    schema_version: Literal[1]
    name: str = Field(min_length=1)
    nominal_voltage_v: float = Field(gt=0)
    line_start_m: float = 0.0
    line_end_m: float
    tracks: int = Field(ge=1, le=16)
    substations: list[SubstationConfig] = Field(min_length=1)
    conductors: ConductorConfig
    train_limits: TrainLimitsConfig
    wess: list[WessConfig] = Field(default_factory=list)
    track_paralleling_huts: list[TphConfig] = Field(default_factory=list)

    @field_validator("substations")
    @classmethod
    def _increasing(cls, subs: list[SubstationConfig]) -> list[SubstationConfig]:
        for k in range(1, len(subs)):
            if not subs[k].chainage_m > subs[k - 1].chainage_m:
                raise ValueError(f"substations[{k}].chainage_m ({subs[k].chainage_m}) must be "
                                 f"greater than substations[{k - 1}].chainage_m "
                                 f"({subs[k - 1].chainage_m}): list them in chainage order")
        return subs

    @model_validator(mode="after")
    def _within_line(self) -> "NetworkConfig":
        if not self.line_end_m > self.line_start_m:
            raise ValueError(f"line_end_m ({self.line_end_m}) must exceed line_start_m "
                             f"({self.line_start_m})")
        vmax = self.train_limits.max_voltage_v
        for k, s in enumerate(self.substations):
            if not self.line_start_m <= s.chainage_m <= self.line_end_m:
                raise ValueError(f"substations[{k}].chainage_m ({s.chainage_m}) is outside the "
                                 f"line [{self.line_start_m}, {self.line_end_m}]")
            if not s.no_load_voltage_v < vmax:
                raise ValueError(f"substations[{k}].no_load_voltage_v ({s.no_load_voltage_v:g} V) "
                                 f"must be below train_limits.max_voltage_v ({vmax:g} V): trains "
                                 "could not run (or regenerate) on a line held above their limit")
        for k, h in enumerate(self.track_paralleling_huts):
            if not self.line_start_m <= h.chainage_m <= self.line_end_m:
                raise ValueError(f"track_paralleling_huts[{k}].chainage_m ({h.chainage_m}) is "
                                 f"outside the line [{self.line_start_m}, {self.line_end_m}]")
        _check_wess(self.wess, self)
        return self


def _check_wess(wess: list[WessConfig], net: NetworkConfig) -> None:
    names = set()
    for k, w in enumerate(wess):
        if not net.line_start_m <= w.chainage_m <= net.line_end_m:
            raise ValueError(f"wess[{k}].chainage_m ({w.chainage_m}) is outside the line "
                             f"[{net.line_start_m}, {net.line_end_m}]")
        if w.charge_threshold_v >= net.train_limits.max_voltage_v:
            raise ValueError(f"wess[{k}].charge_threshold_v ({w.charge_threshold_v}) must be below "
                             f"train_limits.max_voltage_v ({net.train_limits.max_voltage_v}), "
                             "or braking trains burn their energy before the WESS charges")
        if not w.thresholds_override:
            e_lo = min(s.no_load_voltage_v for s in net.substations)
            e_hi = max(s.no_load_voltage_v for s in net.substations)
            if not w.charge_threshold_v > e_hi:
                raise ValueError(f"wess[{k}].charge_threshold_v ({w.charge_threshold_v:g} V) must be "
                                 f"above the substations' no-load voltage ({e_hi:g} V), or the "
                                 "store charges from the substations (set thresholds_override: "
                                 "true if that is intended)")
            if not w.discharge_threshold_v < e_lo:
                raise ValueError(f"wess[{k}].discharge_threshold_v ({w.discharge_threshold_v:g} V) "
                                 f"must be below the substations' no-load voltage ({e_lo:g} V), or "
                                 "the store discharges into an unloaded line (set "
                                 "thresholds_override: true if that is intended)")
        if w.name in names:
            raise ValueError(f"wess[{k}].name {w.name!r} is used twice")
        names.add(w.name)


class WessFile(Strict):
    """A separate file of WESS (``--wess FILE``) that adds to or replaces a network's own."""

    schema_version: Literal[1]
    replace: bool = True   # true: these replace the network's WESS; false: they are added
    wess: list[WessConfig]


def load_network(path: str | Path) -> NetworkConfig:
    """Read and validate a network YAML file; bad content raises :class:`InputError`."""
    return load_model(path, NetworkConfig)


def load_wess(path: str | Path) -> WessFile:
    """Read and validate a WESS YAML file (``schema_version``, ``replace``, ``wess: [...]``)."""
    return load_model(path, WessFile)


def with_wess(cfg: NetworkConfig, wess: WessFile | list[WessConfig], *, replace: bool | None = None,
              file: str | Path | None = None) -> NetworkConfig:
    """A copy of ``cfg`` whose WESS are replaced by (or extended with) ``wess``.

    The combination is validated again (sites on the line, thresholds below the train
    voltage limit, unique names); a problem raises :class:`InputError` naming ``file``.
    """
    if isinstance(wess, WessFile):
        items, rep = list(wess.wess), wess.replace
    else:
        items, rep = list(wess), True
    if replace is not None:
        rep = replace
    merged = items if rep else list(cfg.wess) + items
    try:
        _check_wess(merged, cfg)
    except ValueError as e:
        raise InputError(str(e), file=file) from None
    return cfg.model_copy(update={"wess": merged})


def load_network_with_wess(path: str | Path, wess_path: str | Path | None = None) -> NetworkConfig:
    """``load_network(path)``, then the WESS of ``wess_path`` if given."""
    cfg = load_network(path)
    if wess_path is not None:
        cfg = with_wess(cfg, load_wess(wess_path), file=wess_path)
    return cfg
