"""The pattern node's parse options as ROS parameters, and its warning report. Pure: the node is duck-typed
(``declare_parameter``, ``has_parameter``, ``get_parameter``), so this imports no rclpy and a node adds three
calls: ``declare(self)`` in __init__, ``parse(..., **read(self))``, ``warning_report(topo, generation)``."""
from __future__ import annotations

from ._text import DEFAULT_LIMITS

# parameter -> default: the machine profile ("" = the pattern's header, else legacy), the empty-transfer
# policy and every parse budget (README "Limits").
PARAMETERS = {"machine": "", "empty_transfer": "warn", **DEFAULT_LIMITS}
MAX_WARNINGS = 20   # warnings listed in one report (each already counts its repeats)


# the node's own parameters besides: its source and how often the file is polled
NODE_PARAMETERS = {"pattern_file": "",    # watched; a save republishes
                   "tying": "jersey20",   # named tying used when no file is given
                   "poll_period": 0.02}   # s; the fallback poll (on Linux inotify sees a save at once)


def declare(node) -> None:
    for name, default in {**NODE_PARAMETERS, **PARAMETERS}.items():
        if not node.has_parameter(name):
            node.declare_parameter(name, default)


def read(node) -> dict:
    """Current options, read at each parse (a `ros2 param set` applies to the next one)."""
    out = {name: int(node.get_parameter(name).value) for name in DEFAULT_LIMITS}
    out["machine"] = str(node.get_parameter("machine").value)
    out["empty_transfer"] = str(node.get_parameter("empty_transfer").value)
    return out


def summary(topo, generation: int, source: str) -> str:
    """The OK status of a published topology."""
    return (f"topology {generation}: {len(topo.loops)} loops, {len(topo.rows)} rows from {source}"
            f" (machine {topo.profile}, {len(topo.warnings)} warnings)")


def warning_report(topo, generation: int):
    """(code, message, line, column) of one WARN status listing the topology's warnings, or None.

    One message, not one per warning: a latched status topic of small depth keeps only the last few."""
    if not topo.warnings:
        return None
    ws = topo.warnings[:MAX_WARNINGS]
    more = len(topo.warnings) - len(ws)
    text = (f"topology {generation}: {len(topo.warnings)} warning(s): " + "; ".join(str(w) for w in ws)
            + (f"; and {more} more" if more else ""))
    return (ws[0].code if len(ws) == 1 else "pattern_warnings"), text, ws[0].line, ws[0].column
