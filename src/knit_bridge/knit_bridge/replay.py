"""Player: ``knit replay BAG`` republishes a recorded bag with its original timing.

Each topic is re-offered with its recorded QoS (latched topics stay latched); messages are
published raw (the recorded CDR bytes, unchanged). /clock: with ``--clock auto`` a recorded /clock
topic is replayed as-is, otherwise /clock is synthesized from the bag's log time at
``--clock-rate`` Hz so that nodes with use_sim_time follow the replay.
"""
from __future__ import annotations

import argparse
import re
import sys
import threading
import time

from . import bagformat
from .bag_reader import BagReader

CLOCK_TOPIC = '/clock'


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='knit replay', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', help='bag directory (with metadata.yaml) or .mcap file')
    ap.add_argument('-r', '--rate', type=float, default=1.0, help='playback rate factor (default 1)')
    ap.add_argument('--start-offset', type=float, default=0.0,
                    help='start this many seconds into the bag (latched topics still get their '
                         'last earlier message)')
    ap.add_argument('-l', '--loop', action='store_true', help='play the bag again and again')
    ap.add_argument('--topics', nargs='+', default=None, help='only these topics')
    ap.add_argument('--topic-regex', default='', help='only topics matching this regex')
    ap.add_argument('--exclude-regex', default='', help='leave out topics matching this regex')
    ap.add_argument('--clock', choices=('auto', 'synth', 'off'), default='auto',
                    help="auto: replay a recorded /clock, else synthesize one; synth: always "
                         "synthesize (a recorded /clock is then not replayed); off: no /clock")
    ap.add_argument('--clock-rate', type=float, default=40.0, help='synthesized /clock rate in Hz')
    ap.add_argument('--delay', type=float, default=0.0, help='wait this long (s) before playing')
    ap.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='TIMEOUT',
                    help='before playing, wait up to TIMEOUT s until every topic has a subscriber')
    return ap


def select_topics(names, topics=None, regex='', exclude=''):
    out = []
    for n in names:
        if topics is not None and n not in topics:
            continue
        if regex and not re.search(regex, n):
            continue
        if exclude and re.search(exclude, n):
            continue
        out.append(n)
    return out


def schedule(log_times_ns, bag_start_ns: int, rate: float):
    """Wall offsets (s, from play start) of messages: (log_time - bag_start) / rate."""
    return [(t - bag_start_ns) / 1e9 / rate for t in log_times_ns]


class Player:
    """The node adapter. Publishing happens from run() in the calling thread."""

    def __init__(self, args, node=None):
        import rclpy  # noqa: F401 - only the adapter needs ROS
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from .msgtypes import message_class

        if args.rate <= 0:
            raise ValueError('--rate must be > 0')
        self.args = args
        self.reader = BagReader(args.bag)
        self.node = node
        log = node.get_logger()
        names = select_topics(list(self.reader.topics), args.topics, args.topic_regex, args.exclude_regex)
        has_clock = CLOCK_TOPIC in names
        if args.clock == 'synth' and has_clock:
            names.remove(CLOCK_TOPIC)
            has_clock = False
        self.synth_clock = args.clock == 'synth' or (args.clock == 'auto' and not has_clock)
        self.pubs = {}
        self.latched = set()
        for name in names:
            info = self.reader.topics[name]
            try:
                cls = message_class(info.type)
            except ImportError as e:
                log.warning(f'not replaying {name}: {e}')
                continue
            o = bagformat.adapt_offer(info.offered_qos)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL if o['history'] == 'keep_all' else HistoryPolicy.KEEP_LAST,
                depth=o['depth'],
                reliability=(ReliabilityPolicy.BEST_EFFORT if o['reliability'] == 'best_effort'
                             else ReliabilityPolicy.RELIABLE),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if o['durability'] == 'transient_local'
                            else DurabilityPolicy.VOLATILE))
            if o['durability'] == 'transient_local':
                self.latched.add(name)
            self.pubs[name] = node.create_publisher(cls, name, qos)
        self.clock_pub = None
        if self.synth_clock and args.clock != 'off':
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
            self._clock_cls = Clock
        self.published = 0
        self.stop = threading.Event()

    def _ok(self):
        import rclpy
        return rclpy.ok() and not self.stop.is_set()

    def _publish_clock(self, bag_ns: int):
        if self.clock_pub is not None:
            m = self._clock_cls()
            m.clock.sec, m.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
            self.clock_pub.publish(m)

    def wait_for_subscribers(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while self._ok() and time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                return True
            time.sleep(0.02)
        return False

    def play_once(self) -> None:
        a = self.args
        start = self.reader.start_ns + int(a.start_offset * 1e9)
        topics = list(self.pubs)
        if a.start_offset > 0:  # last latched message before the offset
            last = {}
            for m in self.reader.messages(topics=[t for t in topics if t in self.latched]):
                if m.log_time >= start:
                    break
                last[m.topic] = m
            for m in last.values():
                self.pubs[m.topic].publish(m.data)
                self.published += 1
        t0 = time.monotonic()
        period = 1.0 / a.clock_rate if a.clock_rate > 0 else float('inf')
        next_clock = t0
        for m in self.reader.messages(topics=topics, start_ns=start):
            due = t0 + (m.log_time - start) / 1e9 / a.rate
            while True:
                if not self._ok():
                    return
                now = time.monotonic()
                if self.clock_pub is not None and now >= next_clock:
                    self._publish_clock(min(start + int((now - t0) * a.rate * 1e9), self.reader.end_ns))
                    next_clock = now + period
                if now >= due:
                    break
                wake = min(due, next_clock) if self.clock_pub is not None else due
                time.sleep(min(max(0.0, wake - now), 0.05))
            self.pubs[m.topic].publish(m.data)
            self.published += 1
        self._publish_clock(self.reader.end_ns)

    def run(self) -> int:
        a = self.args
        if a.wait_for_subscribers > 0 and not self.wait_for_subscribers(a.wait_for_subscribers):
            self.node.get_logger().warning('not every topic has a subscriber; playing anyway')
        if a.delay > 0:
            deadline = time.monotonic() + a.delay
            while self._ok() and time.monotonic() < deadline:
                time.sleep(0.02)
        while self._ok():
            self.play_once()
            if not a.loop:
                break
        return 0

    def close(self):
        self.reader.close()


def cli(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    a = build_parser().parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=['knit_replay'] + ros_args)
    node = player = spin = None
    rc = 1
    try:
        node = rclpy.create_node('knit_player')
        player = Player(a, node)
        node.get_logger().info(f'replaying {player.reader.path}: {sorted(player.pubs)} '
                               f'rate {a.rate} clock {"synth" if player.clock_pub else "bag/off"}')
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        done = threading.Event()
        spin = threading.Thread(target=_spin, args=(ex, done), daemon=True)
        spin.start()
        rc = player.run()
        node.get_logger().info(f'replayed {player.published} messages')
        # let reliable transport deliver the last messages before the publishers go away
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 0
    except (OSError, ValueError) as e:
        print(f'knit replay: {e}', file=sys.stderr)
        rc = 1
    finally:
        if spin is not None:
            done.set()
            spin.join(5)
        if player is not None:
            player.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


def _spin(ex, done):
    """Serve the node's graph events until told to stop (publishing needs no spinning)."""
    import rclpy
    while not done.is_set() and rclpy.ok():
        try:
            ex.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - context shut down by a signal
            break


def main(argv=None):
    sys.exit(cli(argv))


if __name__ == '__main__':
    main()
