"""Thin relay node: /knit/yarn_state -> /knit/yarn_state_thin (float32 positions, at most `rate` Hz, reliable depth 1).

Run it next to the sim (`knit up --only ...,thin`); a viewer across a slow link subscribes to the thin topic.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from knit_interfaces.msg import YarnState, YarnStateThin
from knit_ros.msgconv import ShapeError, arrays, fill
from knit_ros.node import StatusReporter, run
from knit_ros.qos import STREAM, THIN, YARN_STATE, YARN_STATE_THIN, leased

from .thin import Decimator, thin_fields


class ThinNode(Node):
    def __init__(self):
        super().__init__("thin")
        self.declare_parameter("rate", 5.0)  # Hz of wall time; <= 0 relays every yarn state
        self.status = StatusReporter(self)
        self.decimator = Decimator(float(self.get_parameter("rate").value))
        self.pub = self.create_publisher(YarnStateThin, YARN_STATE_THIN, leased(THIN))
        self.create_subscription(YarnState, YARN_STATE, self._on_state, STREAM)
        self.relayed = 0

    def _on_state(self, msg: YarnState):
        if not self.decimator.due(time.monotonic()):
            return
        try:
            out = fill(YarnStateThin(), thin_fields(arrays(msg, ["yarns", "rest_generation", "sim_time"])))
        except (ValueError, ShapeError) as exc:
            self.status.error("bad_yarn_state", f"{YARN_STATE} at sim time {msg.sim_time} s: {exc}",
                              source=YARN_STATE, generation=self.relayed)
            return
        out.header = msg.header
        self.pub.publish(out)
        self.relayed += 1
        if self.relayed == 1:
            self.status.ok(f"relaying {YARN_STATE} -> {YARN_STATE_THIN} (float32 positions, "
                           f"<= {self.get_parameter('rate').value} Hz, reliable, depth 1)", generation=1)


def main(argv=None):
    return run(ThinNode, argv)


if __name__ == "__main__":
    main()
