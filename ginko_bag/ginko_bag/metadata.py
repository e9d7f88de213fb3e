"""rosbag2 Jazzy ``metadata.yaml`` (version 9) and its QoS profile YAML, without rclpy.

Field names, order and forms follow ``rosbag2_storage/yaml.hpp`` and ``qos.cpp`` of Jazzy:
the Jazzy reader throws on any missing field of its version, and in version 9 QoS policies are
enum names (``reliable``, ``transient_local``, ``keep_last``...) with times as ``{sec, nsec}``.
The same document, without the ``rosbag2_bagfile_information`` key, is what rosbag2 stores in
the MCAP metadata record ``rosbag2`` / ``serialized_metadata``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import yaml

from ginko_bag.errors import BagError

METADATA_FILENAME = 'metadata.yaml'
METADATA_VERSION = 9
STORAGE_IDENTIFIER = 'mcap'
ROS_DISTRO = 'jazzy'
TOP_KEY = 'rosbag2_bagfile_information'
# rmw's RMW_DURATION_INFINITE as rosbag2 writes it.
INFINITE_DURATION = (9223372036, 854775807)

HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
# Integer enums of metadata version <= 8 (rmw_qos_*_policy_t values).
_V8_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_V8_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                   4: 'best_available'}
_V8_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
                  4: 'best_available'}
_V8_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
                  4: 'unknown', 5: 'best_available'}

REQUIRED_FIELDS = (
    'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
    'topics_with_message_count', 'compression_format', 'compression_mode',
    'relative_file_paths', 'files', 'custom_data', 'ros_distro')
REQUIRED_TOPIC_FIELDS = (
    'name', 'type', 'serialization_format', 'offered_qos_profiles', 'type_description_hash')


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 records it (``Rosbag2QoS``).

    Durations are ``(sec, nsec)``; infinite is ``INFINITE_DURATION``. Graph queries report
    ``history: unknown`` and ``depth: 0`` for remote publishers, and rosbag2 records that as is.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] = INFINITE_DURATION
    lifespan: tuple[int, int] = INFINITE_DURATION
    liveliness: str = 'automatic'
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (('history', HISTORY), ('reliability', RELIABILITY),
                              ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise BagError(f'QoS {name} {getattr(self, name)!r} is not one of {allowed}',
                               kind='metadata')

    def to_dict(self) -> dict[str, Any]:
        """The version 9 mapping, in rosbag2's key order."""
        return {
            'history': self.history,
            'depth': int(self.depth),
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _time_dict(self.deadline),
            'lifespan': _time_dict(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _time_dict(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> QosProfile:
        """Parse a version 9 mapping, or a version <= 8 one with integer enums."""
        try:
            return cls(
                history=_enum(data['history'], _V8_HISTORY),
                depth=int(data['depth']),
                reliability=_enum(data['reliability'], _V8_RELIABILITY),
                durability=_enum(data['durability'], _V8_DURABILITY),
                deadline=_time_tuple(data['deadline']),
                lifespan=_time_tuple(data['lifespan']),
                liveliness=_enum(data['liveliness'], _V8_LIVELINESS),
                liveliness_lease_duration=_time_tuple(data['liveliness_lease_duration']),
                avoid_ros_namespace_conventions=bool(data['avoid_ros_namespace_conventions']),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise BagError(f'malformed QoS profile {dict(data)!r}: {err}',
                           kind='metadata') from err


def duration_from_ns(nanoseconds: int) -> tuple[int, int]:
    """``(sec, nsec)`` of a duration in nanoseconds, as rmw_time_t holds it."""
    return divmod(int(nanoseconds), 1_000_000_000)


def _time_dict(value: tuple[int, int]) -> dict[str, int]:
    return {'sec': int(value[0]), 'nsec': int(value[1])}


def _time_tuple(value: Mapping[str, Any]) -> tuple[int, int]:
    return int(value['sec']), int(value['nsec'])


def _enum(value: Any, legacy: Mapping[int, str]) -> str:
    if isinstance(value, bool):
        raise ValueError(f'{value!r} is not a policy')
    if isinstance(value, int):
        return legacy[value]
    return str(value).lower()


def qos_profiles_yaml(profiles: Iterable[QosProfile]) -> str:
    """The channel metadata ``offered_qos_profiles`` string (a YAML block list, v9 form).

    rosbag2 stores ``YAML::Dump`` of the profile list there; an empty list dumps as ``[]``.
    """
    items = [p.to_dict() for p in profiles]
    if not items:
        return '[]'
    return yaml.dump(items, Dumper=_Dumper, sort_keys=False, default_flow_style=False).rstrip('\n')


def parse_qos_profiles(value: str | Sequence[Mapping[str, Any]] | None) -> tuple[QosProfile, ...]:
    """Profiles from channel metadata or ``metadata.yaml``, whatever version wrote them."""
    if not value:
        return ()
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise BagError(f'offered_qos_profiles is not YAML: {err}', kind='metadata') from err
        if not value:
            return ()
    if not isinstance(value, list):
        raise BagError('offered_qos_profiles is not a list of profiles', kind='metadata')
    return tuple(QosProfile.from_dict(item) for item in value)


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag with its count (``topics_with_message_count`` entry)."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ''
    message_count: int = 0

    def to_dict(self) -> dict[str, Any]:
        """The ``topics_with_message_count`` item."""
        return {
            'topic_metadata': {
                'name': self.name,
                'type': self.type,
                'serialization_format': self.serialization_format,
                'offered_qos_profiles': [p.to_dict() for p in self.offered_qos_profiles],
                'type_description_hash': self.type_description_hash,
            },
            'message_count': int(self.message_count),
        }


@dataclass(frozen=True)
class FileInfo:
    """One storage file of a bag (``files`` entry)."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int

    def to_dict(self) -> dict[str, Any]:
        """The ``files`` item."""
        return {
            'path': self.path,
            'starting_time': {'nanoseconds_since_epoch': int(self.starting_time_ns)},
            'duration': {'nanoseconds': int(self.duration_ns)},
            'message_count': int(self.message_count),
        }


@dataclass(frozen=True)
class BagMetadata:
    """Everything ``metadata.yaml`` version 9 holds."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    relative_file_paths: tuple[str, ...]
    files: tuple[FileInfo, ...]
    version: int = METADATA_VERSION
    storage_identifier: str = STORAGE_IDENTIFIER
    compression_format: str = ''
    compression_mode: str = ''
    custom_data: Mapping[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO

    @property
    def end_time_ns(self) -> int:
        """Log time of the last message."""
        return self.starting_time_ns + self.duration_ns

    def topic(self, name: str) -> TopicInfo:
        """The topic of that name."""
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information``, in rosbag2's key order."""
        return {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': int(self.duration_ns)},
            'starting_time': {'nanoseconds_since_epoch': int(self.starting_time_ns)},
            'message_count': int(self.message_count),
            'topics_with_message_count': [t.to_dict() for t in self.topics],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': list(self.relative_file_paths),
            'files': [f.to_dict() for f in self.files],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': self.ros_distro,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = 'metadata') -> BagMetadata:
        """Parse the mapping under ``rosbag2_bagfile_information``.

        Raises:
            BagError: A field of the document's version is missing or malformed.
        """
        try:
            version = int(data['version'])
            missing = [k for k in REQUIRED_FIELDS if k not in data] if version >= 9 else []
            if missing:
                raise BagError(f'{source}: version {version} lacks field(s) {", ".join(missing)}',
                               kind='metadata')
            topics = []
            for item in data['topics_with_message_count'] or ():
                meta = item['topic_metadata']
                lacking = [k for k in REQUIRED_TOPIC_FIELDS if k not in meta] \
                    if version >= 9 else []
                if lacking:
                    raise BagError(f'{source}: topic {meta.get("name")!r} lacks field(s) '
                                   f'{", ".join(lacking)}', kind='metadata')
                topics.append(TopicInfo(
                    name=str(meta['name']),
                    type=str(meta['type']),
                    serialization_format=str(meta['serialization_format']),
                    offered_qos_profiles=parse_qos_profiles(meta.get('offered_qos_profiles')),
                    type_description_hash=str(meta.get('type_description_hash') or ''),
                    message_count=int(item['message_count']),
                ))
            files = tuple(
                FileInfo(
                    path=str(f['path']),
                    starting_time_ns=int(f['starting_time']['nanoseconds_since_epoch']),
                    duration_ns=int(f['duration']['nanoseconds']),
                    message_count=int(f['message_count']),
                )
                for f in data.get('files') or ())
            return cls(
                version=version,
                storage_identifier=str(data['storage_identifier']),
                duration_ns=int(data['duration']['nanoseconds']),
                starting_time_ns=int(data['starting_time']['nanoseconds_since_epoch']),
                message_count=int(data['message_count']),
                topics=tuple(topics),
                compression_format=str(data.get('compression_format') or ''),
                compression_mode=str(data.get('compression_mode') or ''),
                relative_file_paths=tuple(str(p) for p in data['relative_file_paths'] or ()),
                files=files,
                custom_data={str(k): str(v) for k, v in (data.get('custom_data') or {}).items()},
                ros_distro=str(data.get('ros_distro') or ''),
            )
        except BagError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise BagError(f'{source}: malformed rosbag2 metadata ({type(err).__name__}: {err})',
                           kind='metadata') from err


def merge_metadata(first: BagMetadata, second: BagMetadata) -> BagMetadata:
    """One bag's metadata from two sets of files (an appended split file after a restart).

    Topics are matched by name and their counts added; type, QoS and hash come from the first
    set that has the topic. Times span both; files are listed in order.
    """
    topics: dict[str, TopicInfo] = {t.name: t for t in first.topics}
    for topic in second.topics:
        old = topics.get(topic.name)
        topics[topic.name] = topic if old is None else TopicInfo(
            old.name, old.type or topic.type, old.serialization_format,
            old.offered_qos_profiles or topic.offered_qos_profiles,
            old.type_description_hash or topic.type_description_hash,
            old.message_count + topic.message_count)
    spans = [(m.starting_time_ns, m.end_time_ns) for m in (first, second) if m.message_count]
    start = min(s for s, _ in spans) if spans else 0
    end = max(e for _, e in spans) if spans else 0
    return BagMetadata(
        starting_time_ns=start, duration_ns=end - start,
        message_count=first.message_count + second.message_count,
        topics=tuple(topics.values()),
        relative_file_paths=first.relative_file_paths + second.relative_file_paths,
        files=first.files + second.files,
        custom_data={**second.custom_data, **first.custom_data},
        ros_distro=first.ros_distro or second.ros_distro)


class _Dumper(yaml.SafeDumper):
    """Indents block sequences under their key, as yaml-cpp (and so rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def serialize_metadata(metadata: BagMetadata) -> str:
    """The MCAP ``rosbag2`` record's ``serialized_metadata``: the fields without the top key."""
    return yaml.dump(metadata.to_dict(), Dumper=_Dumper, sort_keys=False,
                     default_flow_style=False)


def dump_metadata(metadata: BagMetadata) -> str:
    """The text of ``metadata.yaml``."""
    return yaml.dump({TOP_KEY: metadata.to_dict()}, Dumper=_Dumper, sort_keys=False,
                     default_flow_style=False)


def parse_metadata(text: str, *, source: str = METADATA_FILENAME) -> BagMetadata:
    """Parse ``metadata.yaml`` text (with the top key) or a serialized_metadata record."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise BagError(f'{source} is not valid YAML: {str(err).splitlines()[0]}',
                       kind='metadata') from err
    if isinstance(data, dict) and TOP_KEY in data:
        data = data[TOP_KEY]
    if not isinstance(data, dict):
        raise BagError(f'{source} has no {TOP_KEY} mapping', kind='metadata')
    return BagMetadata.from_dict(data, source=source)


def read_metadata(folder: str | os.PathLike[str]) -> BagMetadata:
    """Load ``<folder>/metadata.yaml``.

    Raises:
        BagError: The file is missing or not a complete rosbag2 metadata document.
    """
    path = Path(folder) / METADATA_FILENAME
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError as err:
        raise BagError(f'{path} does not exist', kind='missing') from err
    except (OSError, UnicodeDecodeError) as err:
        raise BagError(f'cannot read {path}: {err}', kind='metadata') from err
    return parse_metadata(text, source=str(path))


def write_metadata(folder: str | os.PathLike[str], metadata: BagMetadata) -> Path:
    """Write ``<folder>/metadata.yaml`` atomically (temp file, fsync, rename).

    A crash while writing leaves either the old file or the new one, never half of one.
    """
    path = Path(folder) / METADATA_FILENAME
    tmp = path.with_name(f'.{METADATA_FILENAME}.tmp')
    with open(tmp, 'w', encoding='utf-8') as stream:
        stream.write(dump_metadata(metadata))
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
