"""A minimal TOML writer for test files generated at test time (tomllib only reads)."""

from __future__ import annotations

import json
import math


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(data: dict, prefix: str = "") -> str:
    """A minimal TOML writer (scalars, arrays, nested tables) for generated test files."""
    lines = []
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{json.dumps(k) if '.' in k else k} = {_toml_value(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            lines += ["", f"[{name}]", to_toml(v, prefix=f"{name}.")]
    return "\n".join(lines) + "\n"


def typed_in(doc: dict, values: dict, folder=None):
    """The vehicle file ``doc`` (a preset's TOML document) with ``values`` typed in, read as a
    file is: ``{"section.key": v, "tire.scaling.LKY": v, "front.hardpoints.upper_ball.z": v}``
    in file units (the tests' reference for a design's vehicle)."""
    import copy

    from rollmatch.inputs.vehicle import vehicle_from_dict

    d = copy.deepcopy(doc)
    for key, v in values.items():
        bits = key.split(".")
        if len(bits) == 4:  # a hardpoint coordinate
            d[bits[0]]["hardpoints"][bits[2]]["xyz".index(bits[3])] = float(v)
        elif bits[0] == "tire":
            d["tire"].setdefault("scaling", {})[bits[2]] = float(v)
        else:
            d[bits[0]][bits[1]] = float(v)
    return vehicle_from_dict(d, source="typed.toml", folder=folder)
