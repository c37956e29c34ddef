"""Re-grow a recorded machine session: the machine events of a bag -> the twin's final topology.

    python -m knit_machine.replay BAG [--knitout OUT.k]

Reads the /knit/machine/* topics of a rosbag2 MCAP bag (knit_bridge's reader; messages are deserialized with
rclpy.serialization, no node, no graph), feeds them to a fresh Twin in the order they were recorded and prints
what the machine knitted; --knitout writes it as a knitout program. For a live replay into the whole graph:
``knit replay BAG --topics /knit/machine/info /knit/machine/pass ...`` with
``knit up follow_machine --only machine_twin,rest_state,sim,rerun``.
"""
from __future__ import annotations

import sys

from .events import KINDS, SEQUENCED, Event
from .growth import Twin

TOPIC_KIND = {topic: kind for kind, (_, topic) in KINDS.items()}
REPLAYED = tuple(KINDS[k][1] for k in ("info",) + SEQUENCED)


def bag_events(bag) -> list[Event]:
    from knit_bridge.bag_reader import BagReader
    from knit_bridge.msgtypes import deserialize

    from . import ros_io

    with BagReader(bag) as reader:
        topics = [t for t in REPLAYED if t in reader.topics]
        return [ros_io.from_msg(TOPIC_KIND[m.topic], deserialize(m.data, m.type)) for m in reader.messages(topics)]


def regrow(events) -> tuple[Twin, list]:
    twin = Twin()
    verdicts = twin.feed_all(events)
    verdicts += twin.skip_gap()  # whatever is still held (a bag cut mid-row) is applied in order
    return twin, verdicts


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m knit_machine.replay", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--knitout", metavar="OUT.k", help="write what the machine knitted as knitout")
    a = ap.parse_args(argv)
    try:
        events = bag_events(a.bag)
    except (OSError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    twin, verdicts = regrow(events)
    faults = [v for v in verdicts if v.kind == "fault"]
    errors = [v for v in verdicts if v.kind in ("error", "gap")]
    t = twin.topology
    print(f"{len(events)} machine events: {twin.rows_done} rows, {len(t.loops) if t else 0} loops, "
          f"{len(faults)} fault(s), {len(errors)} error(s)")
    for v in faults + errors:
        print(f"  {v.kind}: {v.message}")
    if a.knitout:
        with open(a.knitout, "w") as f:
            f.write(twin.knitout())
    return 0 if t is not None else 1


if __name__ == "__main__":
    raise SystemExit(main())
