"""Schema text and type hashes are rosbag2's, built from the installed definitions."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from ginko_bag.errors import SchemaError
from ginko_bag.schemas import (
    SEPARATOR, find_share_dir, message_definition, msg_dependencies, normalize_type_name,
    split_type_name, type_hash)

# What rosbag2's LocalMessageDefinitionSource emits for MarkerArray: depth first, each
# dependency set sorted, every type once, names as written in the .msg files.
MARKER_ARRAY_BLOCKS = [
    'visualization_msgs/Marker',
    'builtin_interfaces/Duration',
    'geometry_msgs/Point',
    'geometry_msgs/Pose',
    'geometry_msgs/Quaternion',
    'geometry_msgs/Vector3',
    'sensor_msgs/CompressedImage',
    'std_msgs/Header',
    'builtin_interfaces/Time',
    'std_msgs/ColorRGBA',
    'visualization_msgs/MeshFile',
    'visualization_msgs/UVCoordinate',
]


def _msg_file(type_name: str) -> str:
    package, namespace, name = split_type_name(type_name)
    return (find_share_dir(package) / namespace / f'{name}.msg').read_text()


def _blocks(text: str) -> list[tuple[str, str]]:
    """(name, text) per block; the root block is named ''."""
    parts = text.split(f'\n{SEPARATOR}\n')
    blocks = [('', parts[0])]
    for part in parts[1:]:
        header, _, body = part.partition('\n')
        assert header.startswith('MSG: ')
        blocks.append((header[len('MSG: '):], body))
    return blocks


def test_marker_array_schema_has_rosbag2_dependency_blocks_in_order() -> None:
    definition = message_definition('visualization_msgs/msg/MarkerArray')
    blocks = _blocks(definition.text)
    assert definition.encoding == 'ros2msg'
    assert definition.name == 'visualization_msgs/msg/MarkerArray'
    assert [name for name, _ in blocks[1:]] == MARKER_ARRAY_BLOCKS


def test_each_schema_block_is_the_installed_msg_file_verbatim() -> None:
    definition = message_definition('visualization_msgs/msg/MarkerArray')
    blocks = _blocks(definition.text)
    assert blocks[0][1] == _msg_file('visualization_msgs/msg/MarkerArray')
    for name, body in blocks[1:]:
        assert body == _msg_file(name), name


def test_separator_is_a_line_of_80_equals_signs_after_an_empty_line() -> None:
    text = message_definition('ginko_msgs/msg/Configuration').text
    assert f'\n\n{"=" * 80}\nMSG: std_msgs/Header\n' in text


def test_relative_field_types_resolve_to_the_same_package() -> None:
    blocks = [name for name, _ in _blocks(message_definition('ginko_msgs/msg/Model').text)]
    assert 'ginko_msgs/CharacteristicRegion' in blocks
    assert 'ginko_msgs/Box' in blocks
    assert len(blocks) == len(set(blocks))


@pytest.mark.parametrize('type_name', [
    'ginko_msgs/msg/Configuration', 'ginko_msgs/msg/Model', 'visualization_msgs/msg/MarkerArray',
    'std_msgs/msg/String', 'rcl_interfaces/msg/Log'])
def test_type_hash_is_the_type_description_json_hash(type_name: str) -> None:
    package, namespace, name = split_type_name(type_name)
    description = json.loads((find_share_dir(package) / namespace / f'{name}.json').read_text())
    expected = description['type_hashes'][0]['hash_string']
    assert description['type_hashes'][0]['type_name'] == type_name
    assert type_hash(type_name) == expected
    assert message_definition(type_name).type_hash == expected
    assert expected.startswith('RIHS01_') and len(expected) == 7 + 64


@pytest.mark.parametrize('type_name', [
    'ginko_msgs/msg/Configuration', 'ginko_msgs/msg/Model', 'visualization_msgs/msg/MarkerArray'])
def test_schema_text_hashes_to_the_recorded_type_hash_in_rosbags(type_name: str) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    definition = message_definition(type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition.text, type_name))
    assert store.hash_rihs01(type_name) == definition.type_hash


def test_dependencies_skip_primitives_constants_and_comments() -> None:
    text = '# a comment with Foo/Bar words\nint32 A=1\nstring<=5 s\nBox[] boxes\nfloat64[3] v\n'
    assert msg_dependencies(text, 'pkg') == ['pkg/Box']


def test_type_names_normalise_to_the_msg_namespace() -> None:
    assert normalize_type_name('std_msgs/String') == 'std_msgs/msg/String'
    assert normalize_type_name('std_msgs/msg/String') == 'std_msgs/msg/String'


@pytest.mark.parametrize('bad', ['String', 'a/b/c/d', '1pkg/msg/T', ''])
def test_invalid_type_name_raises_schema_error(bad: str) -> None:
    with pytest.raises(SchemaError, match='invalid message type name'):
        message_definition(bad)


def test_unknown_package_raises_schema_error_naming_it() -> None:
    with pytest.raises(SchemaError, match="package 'no_such_msgs' not found"):
        message_definition('no_such_msgs/msg/Nothing')


def test_type_with_only_idl_falls_back_to_ros2idl_blocks(tmp_path: Path) -> None:
    share = tmp_path / 'share' / 'idl_only_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Thing.idl').write_text(
        'module idl_only_msgs {\n  module msg {\n    struct Thing {\n      double x;\n    };\n'
        '  };\n};\n')
    definition = message_definition('idl_only_msgs/msg/Thing', prefixes=[str(tmp_path)])
    assert definition.encoding == 'ros2idl'
    assert definition.text.startswith(f'{SEPARATOR}\nIDL: idl_only_msgs/msg/Thing\n')
    assert definition.type_hash == ''
