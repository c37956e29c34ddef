"""numpy <-> ROS message arrays without Python loops.

Sequence fields of rosidl messages are `array.array`; filling them from raw bytes costs ~1 ms per 1M doubles,
assigning an ndarray or list costs ~100x more. Field types come from the message class itself, so one `fill`
serves every message. No rclpy import: works on any generated message class.
"""
from __future__ import annotations

import array

import numpy as np

# rosidl sequence element type -> (array typecode, numpy dtype)
_SEQ = {
    "double": ("d", np.float64), "float": ("f", np.float32),
    "int8": ("b", np.int8), "uint8": ("B", np.uint8), "int16": ("h", np.int16), "uint16": ("H", np.uint16),
    "int32": ("i", np.int32), "uint32": ("I", np.uint32), "int64": ("q", np.int64), "uint64": ("Q", np.uint64),
}
_SCALAR = {"double": float, "float": float, "boolean": bool, "string": str}


class ShapeError(ValueError):
    """A field's value does not fit the message (wrong type, non-finite float, out-of-range integer)."""


def _seq_type(ftype: str) -> str | None:
    if ftype.startswith("sequence<") and ftype.endswith(">"):
        return ftype[len("sequence<"):-1]
    return None


def fill(msg, fields: dict):
    """Set msg's fields from a dict of numpy arrays / scalars / nested dicts; returns msg."""
    types = msg.get_fields_and_field_types()
    for name, value in fields.items():
        if name not in types:
            raise ShapeError(f"{type(msg).__name__} has no field '{name}'")
        ftype = types[name]
        elem = _seq_type(ftype)
        if isinstance(value, dict):
            fill(getattr(msg, name), value)
        elif elem in _SEQ:
            code, dtype = _SEQ[elem]
            a = np.asarray(value)
            if a.size and dtype in (np.float64, np.float32) and not np.isfinite(a).all():
                raise ShapeError(f"{type(msg).__name__}.{name}: non-finite values")
            if a.size and a.dtype.kind in "iub" and np.dtype(dtype).kind in "iu":
                info = np.iinfo(dtype)
                if a.min() < info.min or a.max() > info.max:
                    raise ShapeError(f"{type(msg).__name__}.{name}: values outside {elem} range")
            buf = array.array(code)   # frombytes of a byte view: one copy (array(code, bytes) is 25x slower)
            buf.frombytes(np.ascontiguousarray(a, dtype=dtype).reshape(-1).view(np.uint8))
            setattr(msg, name, buf)
        elif elem == "string":
            setattr(msg, name, [str(v) for v in value])
        elif ftype in _SCALAR:
            setattr(msg, name, _SCALAR[ftype](value))
        elif ftype in _SEQ:
            setattr(msg, name, int(value))
        else:
            setattr(msg, name, value)
    return msg


def arrays(msg, names=None) -> dict:
    """Read sequence fields as numpy arrays (zero-copy views) and scalars as Python values."""
    types = msg.get_fields_and_field_types()
    out = {}
    for name in names or types:
        ftype = types[name]
        elem = _seq_type(ftype)
        value = getattr(msg, name)
        if elem in _SEQ:
            out[name] = np.frombuffer(value, dtype=_SEQ[elem][1]) if len(value) else np.zeros(0, _SEQ[elem][1])
        elif elem == "string":
            out[name] = list(value)
        elif hasattr(value, "get_fields_and_field_types") and not ftype.startswith(("std_msgs/", "builtin_")):
            out[name] = arrays(value)
        else:
            out[name] = value
    return out
