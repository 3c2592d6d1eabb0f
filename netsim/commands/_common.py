"""Helpers shared by the sub-commands."""

from __future__ import annotations


def load_train(vehicle: str, load: str):
    """(VehicleFile, TrainParams) from a vehicle file name or path."""
    from netsim.foundation.paths import resolve_data_file
    from netsim.vehicle import load_vehicle, train_params
    vpath = resolve_data_file(vehicle, "vehicles")
    veh = load_vehicle(vpath)
    return veh, train_params(veh, load, file=vpath)


def load_line_arg(line: str):
    from netsim.line import load_line
    from netsim.foundation.paths import resolve_data_file
    return load_line(resolve_data_file(line, "lines"))
