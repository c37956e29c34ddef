"""Read a rosbag2 MCAP bag (directory with metadata.yaml, or a single .mcap). No rclpy."""
from __future__ import annotations

import heapq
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


def mcap_paths(bag) -> list[Path]:
    """Every .mcap file of a bag given as directory (metadata.yaml's order, else by split index) or file."""
    p = Path(bag)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f'no bag at {p}')
    meta = p / 'metadata.yaml'
    if meta.is_file():
        info = yaml.safe_load(meta.read_text()).get('rosbag2_bagfile_information', {})
        files = [p / rel for rel in info.get('relative_file_paths', []) if (p / rel).is_file()]
        if files:
            return files
    files = sorted(p.glob('*.mcap'), key=_split_index)
    if not files:
        raise FileNotFoundError(f'no .mcap file in {p}')
    return files


def _split_index(path: Path):
    stem = path.stem.rpartition('_')[2]
    return (int(stem) if stem.isdigit() else -1, path.name)


def mcap_path(bag) -> Path:
    """The (first) .mcap file of a bag given as directory or file."""
    return mcap_paths(bag)[0]


class _File:
    def __init__(self, path: Path, bag):
        self.path = path
        self.f = open(path, 'rb')
        self.r = make_reader(self.f)
        try:
            summary = self.r.get_summary()
        except Exception:  # noqa: BLE001 - a torn file raises various mcap errors
            summary = None
        if summary is None:
            self.f.close()
            raise ValueError(f'{path} has no summary (not finalized?). Recover it: knit bag-recover {bag}')
        self.summary = summary


class BagReader:
    """A bag of one or several (split) MCAP files, read as one: topics, counts, time range, messages in
    log-time order across files."""

    def __init__(self, bag):
        self.paths = mcap_paths(bag)
        self.path = self.paths[0]
        self._files = []
        try:
            for p in self.paths:
                self._files.append(_File(p, bag))
        except Exception:
            self.close()
            raise
        self.summary = self._files[0].summary
        self.header = self._files[0].r.get_header()
        self.topics: dict[str, bagformat.TopicInfo] = {}
        starts, ends = [], []
        for fl in self._files:
            summary = fl.summary
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, ch in summary.channels.items():
                if ch.topic in self.topics:
                    self.topics[ch.topic].message_count += int(counts.get(cid, 0))
                    continue
                schema = summary.schemas.get(ch.schema_id)
                self.topics[ch.topic] = bagformat.TopicInfo(
                    ch.topic, schema.name if schema else '',
                    bagformat.parse_qos(ch.metadata.get('offered_qos_profiles', '')),
                    ch.metadata.get('topic_type_hash', ''), int(counts.get(cid, 0)), ch.message_encoding)
            st = summary.statistics
            if st and st.message_count:
                starts.append(int(st.message_start_time))
                ends.append(int(st.message_end_time))
        self.start_ns = min(starts) if starts else 0
        self.end_ns = max(ends) if ends else 0

    def schema_text(self, type_name: str) -> str:
        for fl in self._files:
            for s in fl.summary.schemas.values():
                if s.name == type_name:
                    return s.data.decode()
        raise KeyError(type_name)

    def messages(self, topics=None, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (across the files of a split bag), optionally only some topics / from a
        log time on."""
        def one(fl):
            for schema, channel, msg in fl.r.iter_messages(
                    topics=list(topics) if topics is not None else None,
                    start_time=start_ns, log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else '', msg.data,
                                 int(msg.log_time), int(msg.publish_time))
        if len(self._files) == 1:
            yield from one(self._files[0])
        else:
            yield from heapq.merge(*(one(fl) for fl in self._files), key=lambda m: m.log_time)

    def close(self):
        for fl in self._files:
            fl.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
