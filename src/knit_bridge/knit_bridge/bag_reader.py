"""Read a rosbag2 MCAP bag (directory with metadata.yaml, or a single .mcap). No rclpy."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import yaml
from mcap.reader import make_reader

from . import bagformat


@dataclass
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time: int        # ns
    publish_time: int    # ns


def mcap_path(bag) -> Path:
    """The .mcap file of a bag given as directory or file."""
    p = Path(bag)
    if p.is_file():
        return p
    if not p.is_dir():
        raise FileNotFoundError(f'no bag at {p}')
    meta = p / 'metadata.yaml'
    if meta.is_file():
        info = yaml.safe_load(meta.read_text()).get('rosbag2_bagfile_information', {})
        for rel in info.get('relative_file_paths', []):
            if (p / rel).is_file():
                return p / rel
    files = sorted(p.glob('*.mcap'))
    if not files:
        raise FileNotFoundError(f'no .mcap file in {p}')
    return files[0]


class BagReader:
    def __init__(self, bag):
        self.path = mcap_path(bag)
        self._f = open(self.path, 'rb')
        self._r = make_reader(self._f)
        try:
            summary = self._r.get_summary()
        except Exception:  # noqa: BLE001 - a torn file raises various mcap errors
            summary = None
        if summary is None:
            self._f.close()
            raise ValueError(f'{self.path} has no summary (not finalized?). '
                             f'Recover it: python -m knit_bridge.bag_recover {bag}')
        self.summary = summary
        self.header = self._r.get_header()
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self.topics: dict[str, bagformat.TopicInfo] = {}
        self._channel_topic = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas.get(ch.schema_id)
            info = bagformat.TopicInfo(
                ch.topic, schema.name if schema else '',
                bagformat.parse_qos(ch.metadata.get('offered_qos_profiles', '')),
                ch.metadata.get('topic_type_hash', ''), int(counts.get(cid, 0)),
                ch.message_encoding)
            self.topics[ch.topic] = info
            self._channel_topic[cid] = ch.topic
        st = summary.statistics
        self.start_ns = int(st.message_start_time) if st else 0
        self.end_ns = int(st.message_end_time) if st else 0

    def schema_text(self, type_name: str) -> str:
        for s in self.summary.schemas.values():
            if s.name == type_name:
                return s.data.decode()
        raise KeyError(type_name)

    def messages(self, topics=None, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, optionally only some topics / from a log time on."""
        for schema, channel, msg in self._r.iter_messages(
                topics=list(topics) if topics is not None else None,
                start_time=start_ns, log_time_order=True):
            yield BagMessage(channel.topic, schema.name if schema else '', msg.data,
                             int(msg.log_time), int(msg.publish_time))

    def close(self):
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
