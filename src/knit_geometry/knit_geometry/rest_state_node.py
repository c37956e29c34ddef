"""Rest-state node: latched topology -> latched rest state (yarns + bindings) and a MarkerArray of the yarns.

The build runs on a worker thread (knit_ros.latest): the topology callback returns at once, and a newer
topology supersedes one still waiting or being built (latest wins), so a flood of edits queues no work.
"""
from __future__ import annotations

import threading

import numpy as np
from geometry_msgs.msg import Point
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from knit_interfaces.msg import RestState as RestStateMsg
from knit_interfaces.msg import Topology as TopologyMsg
from knit_ros.latest import LatestWorker
from knit_ros.msgconv import arrays, fill
from knit_ros.node import PublisherWatch, StatusReporter, run
from knit_ros.qos import LATCHED, MARKERS, REST_STATE, TOPOLOGY, leased
from knit_spline import catmull_rom
from knit_topology import convert

from . import budget, build_rest_state, params, to_fields


class RestStateNode(Node):
    def __init__(self, **kwargs):  # kwargs: rclpy Node options (context=... in tests)
        super().__init__("rest_state", **kwargs)
        params.declare(self)   # every geometry parameter, same name and unit (see GeometryParams)
        budget.declare(self)   # work budgets, checked on the topology's counts first (README "Limits")
        self.status = StatusReporter(self)
        self.pub = self.create_publisher(RestStateMsg, REST_STATE, leased(LATCHED))
        # The markers (RViz/Foxglove) cost ~35 ms of Python per rest state: built only while someone listens,
        # and for the newest rest state as soon as a listener appears.
        self.markers = self.create_publisher(MarkerArray, MARKERS, leased(LATCHED),
                                             event_callbacks=PublisherEventCallbacks(matched=self._on_marker_match))
        self.generation = 0
        self._last = None          # the newest published rest state message
        self._markers_lock = threading.Lock()   # two threads publish markers (worker, and a listener's match)
        self._markers_gen = 0                   # generation of the latched markers: never replaced by an older one
        # The pattern node may run on another host (the machine side): say so when it goes silent.
        self.watch = PublisherWatch(self, self.status, TopologyMsg, TOPOLOGY, lambda: self.generation)
        self.worker = LatestWorker("rest-state-build")
        self.create_subscription(TopologyMsg, TOPOLOGY, self._on_topology, LATCHED)

    def _on_topology(self, msg: TopologyMsg):
        geometry, limits = params.read(self), budget.read(self)  # read here; the build gets a snapshot
        self.worker.submit(lambda: self._build(msg, geometry, limits), lambda out, exc: self._done(msg, out, exc))

    @staticmethod
    def _build(msg: TopologyMsg, geometry, limits):
        fields = arrays(msg)
        budget.check(budget.estimate_fields(fields, geometry), limits)   # before any Loop is rebuilt
        topo = convert.from_fields(fields)
        return fill(RestStateMsg(), to_fields(build_rest_state(topo, geometry, limits=limits)))

    def _done(self, msg: TopologyMsg, result, exc):
        if exc is not None:  # any failure keeps the last good rest state
            self.status.error(getattr(exc, "code", "rest_state_failed"),
                              f"topology {msg.generation} from {msg.source}: {exc}",
                              source=msg.source, generation=self.generation)
            return
        out = result
        self.generation += 1
        out.generation = self.generation
        out.topology_generation = msg.generation
        out.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(out)
        self._last = out
        n_pts = len(out.yarns.points) // 3
        self.status.ok(f"rest state {self.generation}: {len(out.yarns.point_offsets) - 1} yarns, {n_pts} control "
                       f"points, {len(out.bindings.row_offsets) - 1 if len(out.bindings.row_offsets) else 0} "
                       f"binding constraints (topology {msg.generation})", generation=self.generation)
        if self.markers.get_subscription_count():      # last: the sim and the status need not wait for RViz
            self._publish_markers(out)

    def _on_marker_match(self, info):
        last = self._last
        if (info.total_count_change > 0 or info.current_count_change > 0) and last is not None:
            self._publish_markers(last)

    def _publish_markers(self, rest: RestStateMsg):
        try:
            markers = yarn_markers(rest, rest.header.stamp)
            with self._markers_lock:
                if rest.generation >= self._markers_gen:
                    self._markers_gen = rest.generation
                    self.markers.publish(markers)
        except Exception as exc:  # noqa: BLE001 - the rest state is out; a marker failure must not stop the node
            self.status.error("markers_failed", f"markers of rest state {rest.generation}: {exc}",
                              generation=rest.generation)

    def close(self):
        self.worker.close()


def yarn_markers(rest: RestStateMsg, stamp, per_segment: int = 4) -> MarkerArray:
    """One LINE_STRIP per yarn, sampled from the spline, for RViz/Foxglove users."""
    pts = np.frombuffer(rest.yarns.points, np.float64).reshape(-1, 3)
    offs = np.frombuffer(rest.yarns.point_offsets, np.uint32)
    tension = np.frombuffer(rest.yarns.tension, np.float64)
    radius = np.frombuffer(rest.yarns.radius, np.float64)
    out = MarkerArray()
    out.markers.append(Marker(action=Marker.DELETEALL))
    for i in range(len(offs) - 1):
        poly = catmull_rom(float(tension[i])).sample(pts[offs[i]:offs[i + 1]], per_segment)
        m = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, id=i, ns="yarns")
        m.header.frame_id = "fabric"
        if stamp is not None:
            m.header.stamp = stamp
        m.scale.x = 2.0 * float(radius[i])
        hue = (i * 0.618034) % 1.0
        m.color.r, m.color.g, m.color.b, m.color.a = 0.5 + 0.5 * np.cos(6.283 * hue), 0.5 + 0.5 * np.cos(
            6.283 * (hue - 1 / 3)), 0.5 + 0.5 * np.cos(6.283 * (hue - 2 / 3)), 1.0
        m.pose.orientation.w = 1.0
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in poly]
        out.markers.append(m)
    return out


def main(argv=None):
    return run(RestStateNode, argv)


if __name__ == "__main__":
    main()
