"""Message classes by type name and CDR (de)serialization (rclpy.serialization; no graph, no init)."""
from __future__ import annotations

import importlib
from functools import lru_cache

from . import msgdefs


@lru_cache(maxsize=None)
def message_class(type_name: str):
    """'pkg/msg/Type' (or 'pkg/Type') -> the generated Python class; ImportError if not installed."""
    pkg, name = msgdefs.split_type(type_name)
    try:
        mod = importlib.import_module(f'{pkg}.msg')
        return getattr(mod, name)
    except (ImportError, AttributeError) as e:
        raise ImportError(f'message type {pkg}/msg/{name} is not importable '
                          f'(is the workspace sourced?): {e}') from e


def deserialize(data: bytes, type_name: str):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, message_class(type_name))


def serialize(msg) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)
