"""rosbag2 (Jazzy, metadata version 9) conventions: QoS profile YAML and metadata.yaml. No rclpy.

A QoS profile is a plain dict in rosbag2's v9 form::

    {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable', 'durability': 'transient_local',
     'deadline': {'sec': .., 'nsec': ..}, 'lifespan': {...}, 'liveliness': 'automatic',
     'liveliness_lease_duration': {...}, 'avoid_ros_namespace_conventions': False}

In the MCAP channel metadata ``offered_qos_profiles`` it is a YAML *string* holding a list; in
metadata.yaml the same list is a YAML list. Both are produced from the same dicts here so that
readers that match connections by QoS (rosbags) see identical values.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import yaml

INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # rmw "infinite" duration as rosbag2 writes it
METADATA_VERSION = 9

_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown', 4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown', 4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown', 5: 'best_available'}


def _duration(d) -> dict:
    if d is None:
        return dict(INFINITE)
    if isinstance(d, dict):
        return {'sec': int(d.get('sec', 0)), 'nsec': int(d.get('nsec', 0))}
    sec, nsec = d
    sec, nsec = int(sec), int(nsec)
    if (sec, nsec) == (0, 0) or sec >= INFINITE['sec']:
        # rmw reports "unset" (0) or infinite for deadline/lifespan/lease; rosbag2 stores infinite
        return dict(INFINITE)
    return {'sec': sec, 'nsec': nsec}


def _enum(value, table) -> str:
    if isinstance(value, str):
        return value.lower()
    return table.get(int(value), 'unknown')


def qos_dict(history='keep_last', depth=10, reliability='reliable', durability='volatile',
             deadline=None, lifespan=None, liveliness='automatic', liveliness_lease_duration=None,
             avoid_ros_namespace_conventions=False) -> dict:
    """Build a v9 QoS dict. Enums may be rmw integers or names; durations (sec, nsec) tuples."""
    return {
        'history': _enum(history, _HISTORY),
        'depth': int(depth),
        'reliability': _enum(reliability, _RELIABILITY),
        'durability': _enum(durability, _DURABILITY),
        'deadline': _duration(deadline),
        'lifespan': _duration(lifespan),
        'liveliness': _enum(liveliness, _LIVELINESS),
        'liveliness_lease_duration': _duration(liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: list[dict]) -> str:
    """Channel-metadata form: a YAML string holding the list of profiles."""
    return yaml.safe_dump(list(profiles), default_flow_style=None, sort_keys=False)


def parse_qos(value) -> list[dict]:
    """Inverse of qos_yaml; also accepts a list already parsed (metadata.yaml) or older int enums."""
    if value is None or value == '':
        return []
    data = yaml.safe_load(value) if isinstance(value, str) else value
    if not isinstance(data, list):
        raise ValueError(f'offered_qos_profiles must be a list, got {type(data).__name__}')
    out = []
    for p in data:
        out.append(qos_dict(
            history=p.get('history', 'keep_last'), depth=p.get('depth', 0),
            reliability=p.get('reliability', 'reliable'), durability=p.get('durability', 'volatile'),
            deadline=p.get('deadline'), lifespan=p.get('lifespan'),
            liveliness=p.get('liveliness', 'automatic'),
            liveliness_lease_duration=p.get('liveliness_lease_duration'),
            avoid_ros_namespace_conventions=p.get('avoid_ros_namespace_conventions', False)))
    return out


def adapt_request(offers: list[dict]) -> dict:
    """rosbag2 recorder rule: request reliable / transient_local only if every publisher offers it."""
    reliable = bool(offers) and all(o['reliability'] == 'reliable' for o in offers)
    latched = bool(offers) and all(o['durability'] == 'transient_local' for o in offers)
    return {'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if latched else 'volatile'}


def request_profile(offers: list[dict], depth: int) -> dict:
    """The profile a recorder subscribes with (knit_ros.qos.profile takes it): keep_last ``depth`` and
    adapt_request's reliability and durability."""
    return {'history': 'keep_last', 'depth': int(depth), **adapt_request(offers)}


def offered_qos(endpoint_infos) -> list[dict]:
    """v9 QoS dicts of the profiles publishers offer (rclpy TopicEndpointInfo, duck-typed)."""
    def dur(d):
        ns = int(d.nanoseconds)
        return ns // 1_000_000_000, ns % 1_000_000_000
    out = []
    for info in endpoint_infos:
        q = info.qos_profile
        out.append(qos_dict(
            history=int(q.history), depth=q.depth, reliability=int(q.reliability),
            durability=int(q.durability), deadline=dur(q.deadline), lifespan=dur(q.lifespan),
            liveliness=int(q.liveliness), liveliness_lease_duration=dur(q.liveliness_lease_duration),
            avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions))
    return out


DEFAULT_TOPICS = r'^/knit/.*|^/clock$'   # what a recorder given no topics records


def select_topic(name: str, topics: list[str], regex: str) -> bool:
    """Recorder selection: explicit list and/or regex (union); both empty -> all /knit/* topics and /clock."""
    if not topics and not regex:
        return re.search(DEFAULT_TOPICS, name) is not None
    return name in topics or (bool(regex) and re.search(regex, name) is not None)


@dataclass(frozen=True)
class TopicPlan:
    """How a recorder records one discovered topic."""
    type_name: str
    offers: list        # v9 QoS dicts the publishers offer (the bag's offered_qos_profiles)
    type_hash: str
    request: dict       # the profile it subscribes with (request_profile)


def plan_topic(name: str, types: list[str], endpoint_infos, topics: list[str], regex: str, depth: int,
               message_class, normalize_type, type_hash):
    """A recorder's decision on a discovered topic: None (not selected, or no publisher yet, so its QoS is
    unknown: look again later), a str (never record it: why) or a TopicPlan. The type helpers are passed in
    (knit_bridge.msgtypes / msgdefs) so that this stays free of the message packages."""
    if not select_topic(name, topics, regex):
        return None
    if len(types) != 1:
        return f'has {len(types)} types {types}'
    if not endpoint_infos:
        return None
    type_name = normalize_type(types[0])
    try:
        message_class(type_name)
        offers = offered_qos(endpoint_infos)
        th = type_hash(type_name) or str(getattr(endpoint_infos[0], 'topic_type_hash', ''))
    except (ImportError, FileNotFoundError, ValueError) as e:
        return str(e)
    return TopicPlan(type_name, offers, th, request_profile(offers, depth))


def adapt_offer(offers: list[dict]) -> dict:
    """Player rule: re-offer the recorded QoS (first profile), with a usable depth.

    rmw endpoint info reports depth 0; a latched topic is then re-offered with depth 1 (the
    last message, like the original latched publishers), other topics with depth 10.
    """
    if not offers:
        return qos_dict()
    o = dict(offers[0])
    if len(offers) > 1:
        o.update(adapt_request(offers))
    if o.get('depth', 0) <= 0:
        o['depth'] = 1 if o['durability'] == 'transient_local' else 10
    if o['history'] not in ('keep_last', 'keep_all'):
        o['history'] = 'keep_last'
    return o


@dataclass
class TopicInfo:
    name: str
    type: str                    # pkg/msg/Type
    offered_qos: list = field(default_factory=list)
    type_hash: str = ''
    message_count: int = 0
    serialization_format: str = 'cdr'


def metadata_dict(topics: list[TopicInfo], relative_path: str, start_ns: int, end_ns: int,
                  ros_distro: str = 'jazzy', custom_data: dict | None = None, files: list | None = None) -> dict:
    """The rosbag2_bagfile_information mapping (v9) for one MCAP file, or for every file of a split bag
    (``files``: dicts with path, start_ns, end_ns, message_count, in order)."""
    count = sum(t.message_count for t in topics)
    if count == 0:
        start_ns = end_ns = 0
    duration = max(0, int(end_ns) - int(start_ns))
    if files is None:
        files = [{'path': relative_path, 'start_ns': start_ns, 'end_ns': end_ns, 'message_count': count}]
    file_entries = [{'path': f['path'], 'starting_time': {'nanoseconds_since_epoch': int(f['start_ns'] or 0)},
                     'duration': {'nanoseconds': max(0, int(f['end_ns']) - int(f['start_ns'] or 0))
                                  if f['message_count'] else 0},
                     'message_count': int(f['message_count'])} for f in files]
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': int(start_ns)},
        'message_count': int(count),
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': t.name, 'type': t.type, 'serialization_format': t.serialization_format,
                'offered_qos_profiles': [dict(q) for q in t.offered_qos],
                'type_description_hash': t.type_hash,
            },
            'message_count': int(t.message_count),
        } for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in file_entries],
        'files': file_entries,
        'custom_data': dict(custom_data or {}),
        'ros_distro': ros_distro,
    }}


def metadata_yaml(*args, **kwargs) -> str:
    return yaml.safe_dump(metadata_dict(*args, **kwargs), default_flow_style=False, sort_keys=False)
