"""Recover a bag whose recorder was SIGKILLed (MCAP without summary/footer, no metadata.yaml).

    knit bag-recover bags/<name>            # in place; keeps <file>.mcap.broken
    knit bag-recover bags/<name> -o bags/fixed
    (also: python -m knit_bridge.bag_recover ...)

It streams the damaged file (every file of a split bag, in order) record by record (mcap StreamReader, no
summary needed), stops at the first truncated/garbled record, and rewrites every complete message (same channels, schemas, QoS
metadata, times and bytes) into a finalized MCAP plus metadata.yaml. No rclpy, no ROS graph.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from . import bagformat
from .bag_reader import mcap_paths
from .bag_writer import BagWriter


def salvage(path) -> tuple[list, list, bool]:
    """(schemas+channels in order, messages, complete) from a possibly truncated MCAP."""
    defs, msgs = [], []
    complete = True
    with open(path, 'rb') as f:
        reader = StreamReader(f, skip_magic=False)
        it = reader.records
        try:
            for rec in it:
                subs = breakup_chunk(rec) if isinstance(rec, Chunk) else [rec]
                for r in subs:
                    if isinstance(r, (Schema, Channel)):
                        defs.append(r)
                    elif isinstance(r, Message):
                        msgs.append(r)
        except Exception:  # truncated tail: keep what was complete  # noqa: BLE001
            complete = False
    return defs, msgs, complete


def recover(bag, out=None) -> dict:
    """Rewrite every complete message of the bag's file(s) (a split bag's files in order) into one finalized
    MCAP plus metadata.yaml; in place (the originals kept as <file>.mcap.broken) or into a new directory."""
    sources = mcap_paths(bag)
    topics, msgs, complete = {}, [], True   # topic -> (schema, channel) of its first definition
    for src in sources:
        defs, file_msgs, ok = salvage(src)
        complete &= ok
        schemas = {d.id: d for d in defs if isinstance(d, Schema)}
        channels = {d.id: d for d in defs if isinstance(d, Channel)}
        for ch in channels.values():
            topics.setdefault(ch.topic, (schemas[ch.schema_id], ch))
        msgs += [(channels[m.channel_id].topic, m) for m in file_msgs]
    src = sources[0]
    in_place = out is None
    bag_dir = Path(bag) if Path(bag).is_dir() else src.parent
    target = Path(out) if out else bag_dir.with_name(bag_dir.name + '.recovering')
    if target.exists():
        shutil.rmtree(target)
    w = BagWriter(target)
    for topic, (s, ch) in topics.items():
        w.add_topic(topic, s.name, bagformat.parse_qos(ch.metadata.get('offered_qos_profiles', '')),
                    type_hash=ch.metadata.get('topic_type_hash', ''), definition=s.data.decode())
    for topic, m in msgs:
        w.write(topic, m.data, m.log_time, m.publish_time)
    w.close()
    result = {'messages': len(msgs), 'channels': len(topics), 'truncated': not complete}
    if in_place:
        for f in sources:
            os.replace(f, f.with_name(f.name + '.broken'))
        shutil.move(str(w.path), str(src))
        new_meta = w.metadata_yaml().replace(w.file_name, src.name)
        (bag_dir / 'metadata.yaml').write_text(new_meta)
        shutil.rmtree(target)
        result['path'] = str(src)
    else:
        result['path'] = str(w.path)
    return result


def cli(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='knit bag-recover', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', help='bag directory or .mcap file')
    ap.add_argument('-o', '--output', help='write the recovered bag to this new directory')
    a = ap.parse_args(argv)
    try:
        r = recover(a.bag, a.output)
    except (OSError, ValueError, KeyError) as e:
        print(f'bag_recover: {e}', file=sys.stderr)
        return 1
    print(f"recovered {r['messages']} messages on {r['channels']} topics "
          f"({'truncated tail dropped' if r['truncated'] else 'file was complete'}) -> {r['path']}")
    return 0


def main(argv=None):
    sys.exit(cli(argv))


if __name__ == '__main__':
    main()
