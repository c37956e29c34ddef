"""Machine events <-> knit_interfaces messages (one generic conversion; no rclpy import)."""
from __future__ import annotations

import importlib

import numpy as np

from .events import KINDS, Event

_CLASSES: dict = {}


def message_class(kind: str):
    if kind not in _CLASSES:
        _CLASSES[kind] = getattr(importlib.import_module("knit_interfaces.msg"), KINDS[kind][0])
    return _CLASSES[kind]


def topic(kind: str) -> str:
    return KINDS[kind][1]


def to_msg(ev: Event, stamp=None):
    """Event -> message; a field the message lacks or a non-finite float is a ValueError naming it."""
    msg = message_class(ev.kind)()
    types = msg.get_fields_and_field_types()
    for name, value in ev.data.items():
        if name not in types:
            raise ValueError(f"{type(msg).__name__} has no field {name!r}")
        t = types[name]
        if t == "double":
            value = float(value)
            if not np.isfinite(value):
                raise ValueError(f"{type(msg).__name__}.{name} is not finite ({value})")
        elif t == "boolean":
            value = bool(value)
        elif t == "string":
            value = str(value)
        elif t.startswith("sequence<string"):
            value = [str(v) for v in value]
        elif t.startswith("sequence<"):
            value = [int(v) for v in value]
        elif t in ("int8", "uint8", "int32", "uint32", "int64", "uint64", "int16", "uint16"):
            value = int(value)
        setattr(msg, name, value)
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def from_msg(kind: str, msg) -> Event:
    data = {}
    for name, t in msg.get_fields_and_field_types().items():
        if name == "header":
            continue
        v = getattr(msg, name)
        if t.startswith("sequence<string"):
            v = list(v)
        elif t.startswith("sequence<"):
            v = [int(x) for x in v]
        data[name] = v
    stamp = msg.header.stamp
    return Event(kind, data, stamp.sec + stamp.nanosec * 1e-9)
