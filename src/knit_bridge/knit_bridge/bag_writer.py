"""rosbag2-compatible MCAP bag writer (directory with <name>_0.mcap + metadata.yaml). No rclpy.

Flush policy (what survives a SIGKILL): messages go into MCAP chunks of at most ``chunk_size``
bytes; a chunk is closed and written when it is full, and ``flush()`` (the recorder calls it every
``flush_period`` s) closes the open chunk and flushes the file to the OS. So after a SIGKILL at most
the last ``flush_period`` seconds are lost; the file then has no summary/footer and no metadata.yaml:
run ``knit bag-recover BAG`` (see bag_recover.py) to rebuild both.

Splitting, as rosbag2 does it: with ``max_bag_size`` (bytes) or ``max_bag_duration`` (s) > 0 the bag is split
into ``<name>_0.mcap``, ``<name>_1.mcap``, ... each finalized (summary, footer) when the next one opens;
metadata.yaml lists every file (relative_file_paths and files) so rosbag2 tools, rosbags and our
BagReader read the whole session.
"""
from __future__ import annotations

import os
from pathlib import Path

from mcap.writer import CompressionType, Writer

from . import bagformat, msgdefs

PROFILE = 'ros2'
LIBRARY = 'knit_bridge bag_writer (mcap python)'


class BagWriter:
    def __init__(self, bag_dir, chunk_size: int = 256 * 1024, ros_distro: str = 'jazzy',
                 max_bag_size: int = 0, max_bag_duration: float = 0.0):
        if not (max_bag_size >= 0 and max_bag_duration >= 0):
            raise ValueError(f'max_bag_size (bytes) and max_bag_duration (s) must be >= 0 (0 = no split), got '
                             f'{max_bag_size!r}, {max_bag_duration!r}')
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists() and any(self.bag_dir.iterdir()):
            raise FileExistsError(f'bag directory {self.bag_dir} exists and is not empty')
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.chunk_size = int(chunk_size)
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(max_bag_duration * 1e9)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._defs: dict[str, tuple] = {}     # topic -> (type, schema text, channel metadata), for the next file
        self.topics: dict[str, bagformat.TopicInfo] = {}
        self.files: list[dict] = []           # per file: path, start/end ns, message_count (metadata.yaml)
        self.start_ns: int | None = None
        self.end_ns = 0
        self.ros_distro = ros_distro
        self.closed = False
        self._open_file()

    def _open_file(self) -> None:
        self.file_name = f'{self.bag_dir.name}_{len(self.files)}.mcap'
        self.path = self.bag_dir / self.file_name
        self._f = open(self.path, 'wb')
        self._w = Writer(self._f, chunk_size=self.chunk_size, compression=CompressionType.NONE,
                         enable_crcs=False)
        self._w.start(profile=PROFILE, library=LIBRARY)
        self.files.append({'path': self.file_name, 'start_ns': None, 'end_ns': 0, 'message_count': 0})
        self._bytes = 0
        self._schemas, self._channels = {}, {}
        for name, (type_name, text, meta) in self._defs.items():
            self._register(name, type_name, text, meta)

    def _register(self, name, type_name, text, meta) -> None:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._w.register_schema(name=type_name, encoding='ros2msg', data=text.encode())
        self._channels[name] = self._w.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[type_name], metadata=meta)

    def _split_due(self, log_time_ns: int, size: int) -> bool:
        f = self.files[-1]
        if not f['message_count']:
            return False  # never an empty file
        if self.max_bag_size and self._bytes + size > self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns and log_time_ns - f['start_ns'] >= self.max_bag_duration_ns)

    def _finish_file(self) -> None:
        self._w.finish()
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()

    def add_topic(self, name: str, type_name: str, offered_qos: list[dict],
                  type_hash: str | None = None, definition: str | None = None) -> None:
        """Register a topic (idempotent). definition defaults to the installed .msg files."""
        if name in self._channels:
            return
        type_name = msgdefs.normalize_type(type_name)
        known = next((d[1] for d in self._defs.values() if d[0] == type_name), None)
        text = definition if definition is not None else known if known is not None else \
            msgdefs.full_definition(type_name)
        th = type_hash if type_hash is not None else msgdefs.type_hash(type_name)
        meta = {'offered_qos_profiles': bagformat.qos_yaml(offered_qos), 'topic_type_hash': th}
        self._defs[name] = (type_name, text, meta)
        self._register(name, type_name, text, meta)
        self.topics[name] = bagformat.TopicInfo(name, type_name, list(offered_qos), th)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None):
        if self.closed:
            raise RuntimeError('bag is closed')
        ch = self._channels.get(topic)
        if ch is None:
            raise KeyError(f'topic {topic} was not added')
        pt = log_time_ns if publish_time_ns is None else publish_time_ns
        if self._split_due(int(log_time_ns), len(data)):
            self._finish_file()
            self._open_file()
            ch = self._channels[topic]
        self._w.add_message(channel_id=ch, log_time=int(log_time_ns), data=bytes(data),
                            publish_time=int(pt), sequence=0)
        self._bytes += len(data) + 31  # + the MCAP message record's header
        f = self.files[-1]
        f['message_count'] += 1
        f['start_ns'] = int(log_time_ns) if f['start_ns'] is None else min(f['start_ns'], int(log_time_ns))
        f['end_ns'] = max(f['end_ns'], int(log_time_ns))
        self.topics[topic].message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = int(log_time_ns)
        self.end_ns = max(self.end_ns, int(log_time_ns))

    def flush(self) -> None:
        """Close the open chunk (if any) and hand everything written so far to the OS."""
        if self.closed:
            return
        fin = getattr(self._w, '_Writer__finalize_chunk', None)
        if fin is not None:
            fin()
        self._f.flush()

    def metadata_yaml(self) -> str:
        return bagformat.metadata_yaml(list(self.topics.values()), self.file_name,
                                       self.start_ns or 0, self.end_ns, ros_distro=self.ros_distro,
                                       files=self.files)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        text = self.metadata_yaml()
        self._w.add_metadata('rosbag2', {'serialized_metadata': text, 'ros_distro': self.ros_distro})
        self._finish_file()
        tmp = self.bag_dir / 'metadata.yaml.tmp'
        tmp.write_text(text)
        os.replace(tmp, self.bag_dir / 'metadata.yaml')

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
