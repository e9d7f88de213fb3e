"""Message definitions and type hashes, built from the ament prefixes exactly as rosbag2 does.

rosbag2 (``rosbag2_cpp/message_definitions/local_message_definition_source.cpp``) stores, per
type, the root ``.msg`` text followed by one block per dependency, depth first in sorted order,
each block preceded by a newline, a line of 80 ``=`` and ``MSG: pkg/Type``. Dependencies are the
field types as written in the ``.msg`` file (``Marker`` in ``visualization_msgs`` becomes
``visualization_msgs/Marker``). Types without a ``.msg`` fall back to ``.idl`` blocks
(``ros2idl``). The type hash is the ``RIHS01_`` string of the type description ``.json`` that
rosidl installs next to the ``.msg``.

No rclpy here: the offline tools and the tests use this module without a ROS graph.
"""
from __future__ import annotations

import functools
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

from ginko_bag.errors import SchemaError

SEPARATOR = '=' * 80
ROS2MSG = 'ros2msg'
ROS2IDL = 'ros2idl'

# Field types of .msg lines, as rosbag2 matches them ("foo_msgs/Bar" in "foo_msgs/Bar[] bar").
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'})
_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_NAME})/(?:({_NAME})/)?({_NAME})$')
_MAX_DEPTH = 50


@dataclass(frozen=True)
class MessageDefinition:
    """A type's full definition as stored in an MCAP schema record.

    Attributes:
        name: The type name in rosbag2's form, ``pkg/msg/Type``.
        encoding: ``ros2msg`` or ``ros2idl``.
        text: The concatenated definition text.
        type_hash: ``RIHS01_<sha256 hex>``, or ``''`` when no type description is installed.
    """

    name: str
    encoding: str
    text: str
    type_hash: str


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into package, namespace and type.

    >>> split_type_name('std_msgs/Header')
    ('std_msgs', 'msg', 'Header')
    >>> split_type_name('ginko_msgs/msg/Model')
    ('ginko_msgs', 'msg', 'Model')
    """
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise SchemaError(
            f'invalid message type name {type_name!r}: expected pkg/msg/Type or pkg/Type')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def normalize_type_name(type_name: str) -> str:
    """The ``pkg/msg/Type`` form rosbag2 uses for topic types and schema names.

    >>> normalize_type_name('std_msgs/String')
    'std_msgs/msg/String'
    """
    package, namespace, name = split_type_name(type_name)
    return f'{package}/{namespace}/{name}'


def ament_prefixes() -> tuple[str, ...]:
    """The prefixes of ``AMENT_PREFIX_PATH``, first one winning like ament_index."""
    return tuple(p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p)


def find_share_dir(package: str, prefixes: Sequence[str] | None = None) -> Path:
    """A package's share directory, found as ``ament_index_cpp`` finds it.

    The first prefix that registers the package in its resource index wins; a prefix with a bare
    ``share/<package>`` folder is accepted after that so unregistered test prefixes work too.
    """
    prefixes = ament_prefixes() if prefixes is None else prefixes
    for prefix in prefixes:
        marker = Path(prefix, 'share', 'ament_index', 'resource_index', 'packages', package)
        if marker.exists():
            return Path(prefix, 'share', package)
    for prefix in prefixes:
        share = Path(prefix, 'share', package)
        if share.is_dir():
            return share
    raise SchemaError(
        f'package {package!r} not found in AMENT_PREFIX_PATH ({os.pathsep.join(prefixes)}): '
        'source the workspace that provides it')


def msg_dependencies(text: str, package: str) -> list[str]:
    """Field types a ``.msg`` text depends on, sorted and as written (rosbag2's std::set).

    >>> msg_dependencies('Marker[] markers\\nstd_msgs/Header header\\nint32 A=1\\n', 'v')
    ['std_msgs/Header', 'v/Marker']
    """
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


def idl_dependencies(text: str) -> list[str]:
    """Types an ``.idl`` text includes, sorted (``pkg/msg/Type``)."""
    return sorted({m.group(1) for m in _IDL_INCLUDE.finditer(text)})


def _read_definition(type_name: str, extension: str, prefixes: Sequence[str]) -> str | None:
    package, namespace, name = split_type_name(type_name)
    path = find_share_dir(package, prefixes) / namespace / f'{name}{extension}'
    try:
        return path.read_text(encoding='utf-8')
    except FileNotFoundError:
        return None


def _concatenate(
    root: str,
    load: Callable[[str], str | None],
    dependencies: Callable[[str, str], Iterable[str]],
    tag: str,
) -> str:
    """Depth-first concatenation with one block per dependency, each type once."""
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaError(f'definition of {root} nests deeper than {_MAX_DEPTH} levels')
        text = load(type_name)
        if text is None:
            raise SchemaError(f'no .{tag.lower()} definition of {type_name} in AMENT_PREFIX_PATH')
        result = text
        package = split_type_name(type_name)[0]
        for dep in dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                result += f'\n{SEPARATOR}\n{tag}: {dep}\n' + append(dep, depth - 1)
        return result

    return append(root, _MAX_DEPTH)


@functools.lru_cache(maxsize=512)
def _definition_cached(type_name: str, prefixes: tuple[str, ...]) -> MessageDefinition:
    name = normalize_type_name(type_name)
    if _read_definition(name, '.msg', prefixes) is not None:
        text = _concatenate(
            name, lambda t: _read_definition(t, '.msg', prefixes), msg_dependencies, 'MSG')
        encoding = ROS2MSG
    elif _read_definition(name, '.idl', prefixes) is not None:
        text = f'{SEPARATOR}\nIDL: {name}\n' + _concatenate(
            name, lambda t: _read_definition(t, '.idl', prefixes),
            lambda text, _pkg: idl_dependencies(text), 'IDL')
        encoding = ROS2IDL
    else:
        raise SchemaError(f'no .msg or .idl definition of {name} in AMENT_PREFIX_PATH')
    return MessageDefinition(name, encoding, text, _type_hash(name, prefixes))


def message_definition(
    type_name: str, *, prefixes: Sequence[str] | None = None,
) -> MessageDefinition:
    """The full definition and type hash of a type, as rosbag2 would store them.

    Args:
        type_name: ``pkg/msg/Type`` (or ``pkg/Type``).
        prefixes: Ament prefixes to search; ``AMENT_PREFIX_PATH`` by default.

    Raises:
        SchemaError: The type or one of its dependencies has no definition installed.
    """
    return _definition_cached(type_name, tuple(ament_prefixes() if prefixes is None else prefixes))


def schema_text(type_name: str, *, prefixes: Sequence[str] | None = None) -> str:
    """The ``ros2msg`` (or ``ros2idl``) schema text of a type."""
    return message_definition(type_name, prefixes=prefixes).text


def _type_hash(type_name: str, prefixes: Sequence[str]) -> str:
    package, namespace, name = split_type_name(type_name)
    path = find_share_dir(package, prefixes) / namespace / f'{name}.json'
    try:
        description = json.loads(path.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return ''
    except (OSError, ValueError) as err:
        raise SchemaError(f'unreadable type description {path}: {err}') from err
    wanted = normalize_type_name(type_name)
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''


def type_hash(type_name: str, *, prefixes: Sequence[str] | None = None) -> str:
    """The ``RIHS01_...`` hash rosidl computed for a type, ``''`` if none is installed."""
    prefixes = ament_prefixes() if prefixes is None else prefixes
    return _type_hash(normalize_type_name(type_name), prefixes)
