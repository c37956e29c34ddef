"""Work budgets checked on a message's array sizes before any expensive work. Pure (no rclpy).

A node declares each limit as a ROS parameter (``declare(node)``) and checks the counts it reads from the
message's sequence lengths (``check``); over budget -> LimitExceeded, whose text names the count, the limit,
the node and the parameter that raises it. The README's "Limits" table lists every one.
"""
from __future__ import annotations

from dataclasses import dataclass


class LimitExceeded(ValueError):
    """An input over a stated work budget; ``code`` is 'limit_exceeded'."""

    code = "limit_exceeded"

    def __init__(self, message: str, *, parameter: str = "", limit: int = 0, count: int = 0):
        super().__init__(message)
        self.parameter, self.limit, self.count = parameter, limit, count


@dataclass(frozen=True)
class Limit:
    parameter: str   # ROS parameter name of the node that enforces it
    default: int
    what: str        # what is counted, e.g. "control points"

    def check(self, count: int, value: int | None = None, *, node: str = "", where: str = "") -> None:
        """Raise LimitExceeded when count > value (the parameter's current value; default if None; 0 = off)."""
        limit = self.default if value is None else int(value)
        if limit > 0 and count > limit:
            at = f"{where}: " if where else ""
            raise LimitExceeded(
                f"{at}{count:,} {self.what}, over the limit of {limit:,} {self.what} "
                f"(raise it with the ROS parameter `{self.parameter}`"
                + (f" of node `{node}`, e.g. `-p {self.parameter}:={max(2 * count, limit)}`)" if node else ")"),
                parameter=self.parameter, limit=limit, count=count)


def check_bytes(data, limits: dict, values: dict | None = None, *, node: str = "", where: str = ""):
    """Check a serialized message's size against ``limits['bytes']`` before it is deserialized; returns data."""
    limits["bytes"].check(len(data), (values or {}).get(limits["bytes"].parameter), node=node, where=where)
    return data


def check_all(counts: dict, limits: dict, values: dict | None = None, *, node: str = "", where: str = "") -> None:
    """Check every ``counts[name]`` against ``limits[name]`` (a Limit) with the current ``values[name]``."""
    values = values or {}
    for name, count in counts.items():
        lim = limits[name]
        lim.check(int(count), values.get(lim.parameter), node=node, where=where)


def declare(node, limits: dict) -> None:
    """Declare each Limit as an integer ROS parameter of ``node`` (rclpy Node, duck-typed)."""
    for lim in limits.values():
        if not node.has_parameter(lim.parameter):
            node.declare_parameter(lim.parameter, int(lim.default))


def values(node, limits: dict) -> dict:
    """Current parameter values of ``limits`` on ``node``."""
    return {lim.parameter: int(node.get_parameter(lim.parameter).value) for lim in limits.values()}


# -- the budgets of the stages this package's nodes serve -------------------------------------------------------
# DMS sim (model build): the default scene has 3,260 control points and 923 constraint rows.
SIM = {
    "bytes": Limit("max_message_bytes", 64 * 1024 * 1024, "bytes in one serialized rest state"),
    "points": Limit("max_control_points", 100_000, "control points"),
    "yarns": Limit("max_yarns", 10_000, "yarns"),
    "constraints": Limit("max_constraint_rows", 100_000, "binding constraint rows"),
    "entries": Limit("max_binding_entries", 2_000_000, "binding and spring weight entries"),
}
# Rerun bridge: per message drawn.
BRIDGE = {
    "bytes": Limit("max_message_bytes", 128 * 1024 * 1024, "bytes in one serialized message"),
    "points": Limit("max_control_points", 500_000, "control points"),
    "yarns": Limit("max_yarns", 20_000, "yarns"),
    "bonding": Limit("max_bonding_points", 2_000_000, "bonding points"),
}
# Recorder: per message written.
RECORDER = {
    "bytes": Limit("max_message_bytes", 256 * 1024 * 1024, "bytes in one message"),
}


def rest_state_counts(msg) -> dict:
    """Counts the sim's budgets bound, from a RestState's (or its fields dict's) sequence lengths only."""
    y, b = _get(msg, "yarns"), _get(msg, "bindings")
    return {"points": len(_get(y, "points")) // 3, "yarns": max(len(_get(y, "point_offsets")) - 1, 0),
            "constraints": max(len(_get(b, "row_offsets")) - 1, 0),
            "entries": len(_get(b, "point_index")) + len(_get(b, "spring_point_index"))}


def yarn_counts(msg) -> dict:
    """Counts the bridge's budgets bound for a YarnState or RestState (sequence lengths only)."""
    y = _get(msg, "yarns")
    out = {"points": len(_get(y, "points")) // 3, "yarns": max(len(_get(y, "point_offsets")) - 1, 0)}
    try:
        out["bonding"] = len(_get(msg, "bonding_points")) // 3
    except (AttributeError, KeyError):
        pass
    return out


def _get(obj, name):
    if isinstance(obj, dict):
        v = obj.get(name)
        return () if v is None else v
    return getattr(obj, name)
