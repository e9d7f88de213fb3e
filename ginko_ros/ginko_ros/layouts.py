"""The message layouts ``ginko_ros.cdr`` assumes, held against the ``.msg`` definitions.

The raw codec reads and writes fields at offsets it computes from a layout: which fields a
message has, of which types, in which order. :data:`LAYOUTS` writes that assumption down;
:func:`raw_layout_matches` holds it against a bag's schema (a bag written with other message
definitions is decoded by rosbags instead), and :func:`mismatches` against the ``.msg`` files
installed in the ament prefixes, so a changed definition fails a test (and
``ros2 run ginko_ros check_layouts``) instead of giving garbage. No rclpy import.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

__all__ = ['LAYOUTS', 'installed_fields', 'main', 'mismatches', 'raw_layout_matches',
           'schema_fields']

Fields = tuple[tuple[str, str], ...]

# The fields (type, name) of each type's root definition that the codec assumes, and of the
# types nested in them.
LAYOUTS: dict[str, Fields] = {
    'ginko_msgs/msg/Configuration': (
        ('std_msgs/Header', 'header'), ('uint64', 'step'), ('string[]', 'names'),
        ('float64[]', 'values'), ('uint32', 'episode')),
    'ginko_msgs/msg/ExecutedAction': (
        ('std_msgs/Header', 'header'), ('uint64', 'step'), ('uint32', 'episode'),
        ('string', 'action'), ('uint64', 'command_id'), ('string', 'source'),
        ('bool', 'success'), ('string', 'message')),
    'ginko_msgs/msg/ActionCommand': (
        ('std_msgs/Header', 'header'), ('string', 'action'), ('uint64', 'id'),
        ('string', 'source')),
    'ginko_msgs/msg/LearnerStatus': (
        ('std_msgs/Header', 'header'), ('uint64', 'experiences'), ('uint64', 'last_step'),
        ('uint32', 'last_episode'), ('uint64', 'misclassifications'),
        ('uint64', 'repartitions'), ('uint32', 'regions'), ('uint64', 'model_version'),
        ('uint64', 'refused'), ('uint64', 'duplicates'), ('uint64', 'steps_unseen')),
    'std_msgs/msg/String': (('string', 'data'),),
    'std_msgs/msg/Header': (('builtin_interfaces/Time', 'stamp'), ('string', 'frame_id')),
    'builtin_interfaces/msg/Time': (('int32', 'sec'), ('uint32', 'nanosec')),
}


def schema_fields(text: str) -> Fields:
    """The (type, name) fields of the root message of a ``ros2msg`` schema or ``.msg`` text.

    >>> schema_fields('# a comment\\nuint64 step  # steps\\nstring[] names\\nint8 K = 3\\n')
    (('uint64', 'step'), ('string[]', 'names'))
    """
    fields = []
    for line in text.split('=' * 80)[0].splitlines():
        parts = line.split('#', 1)[0].strip().split(None, 1)
        if len(parts) < 2:
            continue
        kind, rest = parts
        name = re.split(r'[\s=]', rest, maxsplit=1)[0]
        if rest[len(name):].lstrip().startswith('='):
            continue  # a constant
        fields.append(('std_msgs/Header' if kind == 'Header' else kind.replace('/msg/', '/'),
                       name))
    return tuple(fields)


def raw_layout_matches(msgtype: str, schema_text: str) -> bool:
    """Whether the codec's layout of ``msgtype`` fits a bag's schema of it."""
    expected = LAYOUTS.get(msgtype)
    return expected is not None and schema_fields(schema_text) == expected


def installed_fields(msgtype: str) -> Fields:
    """The fields of ``pkg/msg/Type`` as its installed ``share/pkg/msg/Type.msg`` declares them.

    Raises:
        LookupError: the package or its ``.msg`` file is not installed.
    """
    from ament_index_python.packages import get_package_share_directory

    package, _, name = msgtype.split('/')
    path = Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg'
    try:
        return schema_fields(path.read_text(encoding='utf-8'))
    except OSError as err:
        raise LookupError(f'{msgtype}: no readable {path} ({err})') from err


def mismatches() -> dict[str, tuple[Fields, Fields]]:
    """Every type whose installed definition differs from its layout: (assumed, installed)."""
    out = {}
    for msgtype, expected in LAYOUTS.items():
        found = installed_fields(msgtype)
        if found != expected:
            out[msgtype] = (expected, found)
    return out


def main(argv: list[str] | None = None) -> int:
    """``ros2 run ginko_ros check_layouts``: 0 when every installed definition fits, else 1."""
    try:
        bad = mismatches()
    except LookupError as err:
        print(f'check_layouts: {err}', file=sys.stderr)
        return 2
    for msgtype, (expected, found) in bad.items():
        print(f'{msgtype}: the raw codec assumes {list(expected)}, the installed definition '
              f'has {list(found)}')
    if not bad:
        print(f'the installed definitions of {len(LAYOUTS)} types fit the raw codec')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
