"""bag_info/format_info print what `ros2 bag info` prints."""
from __future__ import annotations

from pathlib import Path

from ginko_bag.info import bag_info, format_info, format_size
from ginko_bag.writer import BagWriter

HI = b'\x00\x01\x00\x00\x03\x00\x00\x00hi\x00\x00'


def _bag(tmp_path: Path) -> Path:
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/z', 'std_msgs/msg/String')
        writer.add_topic('/a', 'std_msgs/msg/String')
        for i in range(3):
            writer.write('/z', HI, 1_700_000_000_000_000_000 + i * 500_000_000)
        writer.write('/a', HI, 1_700_000_000_250_000_000)
    return tmp_path / 'run'


def test_info_of_a_folder_comes_from_metadata_yaml(tmp_path: Path) -> None:
    info = bag_info(_bag(tmp_path))
    assert info.source == 'metadata.yaml'
    assert info.files == ('run_0.mcap',)
    assert info.message_count == 4
    assert info.duration_ns == 1_000_000_000
    assert info.storage_identifier == 'mcap' and info.ros_distro == 'jazzy'
    assert {t.name: t.message_count for t in info.topics} == {'/z': 3, '/a': 1}
    assert info.bag_size == (tmp_path / 'run' / 'run_0.mcap').stat().st_size


def test_info_of_the_mcap_file_comes_from_its_summary_and_agrees(tmp_path: Path) -> None:
    folder = _bag(tmp_path)
    from_file = bag_info(folder / 'run_0.mcap')
    from_folder = bag_info(folder)
    assert from_file.source == 'mcap summary'
    for field in ('message_count', 'starting_time_ns', 'duration_ns', 'ros_distro', 'topics'):
        assert getattr(from_file, field) == getattr(from_folder, field), field


def test_format_info_has_ros2_bag_info_lines(tmp_path: Path) -> None:
    lines = format_info(bag_info(_bag(tmp_path))).split('\n')
    assert lines[0] == ''
    assert lines[1] == 'Files:             run_0.mcap'
    assert lines[2].startswith('Bag size:          ') and lines[2].endswith(' KiB')
    assert lines[3] == 'Storage id:        mcap'
    assert lines[4] == 'ROS Distro:        jazzy'
    assert lines[5] == 'Duration:          1.000000000s'
    assert lines[6].startswith('Start:             ') and lines[6].endswith(
        '(1700000000.000000000)')
    assert lines[7].endswith('(1700000001.000000000)')
    assert lines[8] == 'Messages:          4'
    assert lines[9] == ('Topic information: Topic: /a | Type: std_msgs/msg/String | Count: 1 | '
                        'Serialization Format: cdr')
    assert lines[10] == ('                   Topic: /z | Type: std_msgs/msg/String | Count: 3 | '
                         'Serialization Format: cdr')
    assert lines[11] == 'Service:           0'


def test_sizes_are_printed_like_rosbag2() -> None:
    assert [format_size(n) for n in (0, 1023, 1024, 1536 * 1024)] == [
        '0 B', '1023 B', '1.0 KiB', '1.5 MiB']
