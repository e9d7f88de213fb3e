"""`scripts/ginko relearn` and `scripts/ginko bag` as a user runs them, on bags written offline."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ginko_learner.memory import RegionMemory
from helpers import streams
from helpers.cli import ginko

PNG = b'\x89PNG\r\n\x1a\n'


def _one_line_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    assert out.returncode == 2, out.stdout + out.stderr
    text = out.stderr.strip()
    assert text and '\n' not in text and 'Traceback' not in out.stderr, out.stderr
    for needle in needles:
        assert needle in text, text
    return text


def _chunks(path: Path) -> list[tuple[int, int]]:
    from mcap.reader import make_reader

    with open(path, 'rb') as stream:
        return [(c.chunk_start_offset, c.chunk_length)
                for c in make_reader(stream).get_summary().chunk_indexes]


# -- relearn ----------------------------------------------------------------------------------


def test_relearn_of_a_run_folder_reproduces_the_live_learners_memory(bag_of_recording,
                                                                     recording):
    run = bag_of_recording.parent
    out = ginko('relearn', str(run))
    assert out.returncode == 0, out.stderr
    folder = run / 'relearn-incremental-active-conservative'  # default: beside the bag
    assert RegionMemory.load(folder / 'memory.json').to_dict() == recording.memory.to_dict()
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['experiences'] == len(recording.experiences)
    assert summary['relearns_applied'] == 2 and summary['parameters_source'] == 'bag'
    assert summary['regions_total'] == recording.memory.n_regions()
    assert summary['bulk_read'] and summary['vectorised'] and summary['obstacles'] == 2
    # the rate is the experiences over the learning time (both as printed, rounded)
    assert summary['seconds'] > 0
    assert summary['experiences_per_s'] == pytest.approx(
        summary['experiences'] / summary['seconds'], rel=5e-3, abs=0.05)
    model = json.loads((folder / 'model.json').read_text())
    assert model['actions'] == list(recording.memory.actions)
    for action in recording.memory.actions:
        expected = recording.memory.regions(action)
        got = model['regions'][action]
        assert [(r['behaviour'], r['data_count'], r['support']) for r in got] == [
            (list(r.behaviour), r.data_count, r.support) for r in expected]
        assert [r['box']['lower'] for r in got] == [
            [v if abs(v) != float('inf') else None for v in r.box.lower] for r in expected]
        assert (folder / f'regions-{action}.png').read_bytes().startswith(PNG)
    assert f'relearned {len(recording.experiences)} experiences' in out.stdout


def test_relearn_with_another_strategy_writes_beside_the_bag_under_its_name(
        tmp_path, typestore, recording):
    bag = streams.write_bag(tmp_path / 'b', typestore, recording.stream)
    out = ginko('relearn', str(bag), '--repartitioning', 'complete', '--consistency',
                'passive', '--passive-interval', '40', '--boundary', 'liberal',
                '--no-pictures')
    assert out.returncode == 0, out.stderr
    folder = tmp_path / 'relearn-complete-passive-liberal-every40'
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['overrides'] == {'repartitioning': 'complete', 'consistency': 'passive',
                                    'boundary': 'liberal', 'passive_interval': 40}
    memory = RegionMemory.load(folder / 'memory.json')
    assert (memory.consistency, memory.passive_interval) == ('passive', 40)
    assert memory.to_dict() != recording.memory.to_dict()
    assert not list(folder.glob('*.png'))


def test_relearn_of_the_mcap_file_itself_equals_relearn_of_its_folder(
        tmp_path, typestore, recording):
    bag = streams.write_bag(tmp_path / 'b', typestore, recording.stream)
    out = ginko('relearn', str(bag / 'b_0.mcap'), '--out', str(tmp_path / 'o'),
                '--no-pictures')
    assert out.returncode == 0, out.stderr
    assert RegionMemory.load(tmp_path / 'o' / 'memory.json').to_dict() == \
        recording.memory.to_dict()


def test_relearn_refuses_to_write_through_a_symlink_out_of_its_folder(
        bag_of_recording, tmp_path):
    out_dir = tmp_path / 'out'
    out_dir.mkdir()
    victim = tmp_path / 'victim.txt'
    victim.write_text('keep me')
    (out_dir / 'model.json').symlink_to(victim)
    out = ginko('relearn', str(bag_of_recording), '--out', str(out_dir), '--no-pictures')
    _one_line_error(out, 'refusing to write', 'outside --out')
    assert victim.read_text() == 'keep me'
    (out_dir / 'model.json').unlink()
    (out_dir / '.summary.json.tmp').symlink_to(victim)  # a planted temporary name
    assert ginko('relearn', str(bag_of_recording), '--out', str(out_dir),
                 '--no-pictures').returncode == 0
    assert victim.read_text() == 'keep me'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out', 'run', 'victim.txt']


def test_relearn_without_recorded_parameters_needs_params(tmp_path, typestore, recording):
    from ginko_lab.topics import PARAMETERS_TOPIC

    stream = [item for item in recording.stream if item[0] != PARAMETERS_TOPIC]
    bag = streams.write_bag(tmp_path / 'b', typestore, stream)
    _one_line_error(ginko('relearn', str(bag), '--no-pictures'), '--params')
    params = tmp_path / 'learner.json'
    params.write_text(json.dumps(streams.learner_parameters()))
    out = ginko('relearn', str(bag), '--params', str(params), '--out', str(tmp_path / 'j'),
                '--no-pictures')
    assert out.returncode == 0, out.stderr
    assert RegionMemory.load(tmp_path / 'j' / 'memory.json').to_dict() == \
        recording.memory.to_dict()
    ros_params = tmp_path / 'params.yaml'  # a ROS params file: the shipped initial model
    ros_params.write_text('ginko_learner:\n  ros__parameters:\n    repartitioning: incremental\n'
                          '    dead_band: 1.0e-06\n')
    out = ginko('relearn', str(bag), '--params', str(ros_params), '--out',
                str(tmp_path / 'y'), '--no-pictures')
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / 'y' / 'summary.json').read_text())[
        'parameters_source'] == 'given'
    assert RegionMemory.load(tmp_path / 'y' / 'memory.json').to_dict() == \
        recording.memory.to_dict()


def test_relearn_bad_options_and_params_files_are_one_line_errors(
        bag_of_recording, tmp_path):
    _one_line_error(ginko('relearn', str(bag_of_recording), '--passive-interval', '0'),
                    '--passive-interval')
    hostile = tmp_path / 'hostile.yaml'
    hostile.write_text('!!python/object/apply:os.system ["touch pwned"]\n')
    _one_line_error(ginko('relearn', str(bag_of_recording), '--params', str(hostile)),
                    'neither JSON nor YAML')
    assert not (streams.REPO / 'pwned').exists()
    _one_line_error(ginko('relearn', str(bag_of_recording), '--params',
                          str(tmp_path / 'nope.json')), 'no such file')


# -- bad bags ---------------------------------------------------------------------------------


@pytest.fixture
def bad_bags(tmp_path: Path, typestore, recording) -> dict[str, Path]:
    good = streams.write_bag(tmp_path / 'good', typestore, recording.stream, chunk_size=32 * 1024)
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty_0.mcap').write_bytes(b'')
    text = tmp_path / 'notes.mcap'
    text.write_text('these are my notes, not a bag\n' * 20)
    cut = tmp_path / 'cut'
    cut.mkdir()
    start, length = _chunks(good / 'good_0.mcap')[3]
    (cut / 'cut_0.mcap').write_bytes((good / 'good_0.mcap').read_bytes()[:start + length // 2])
    return {'good': good, 'missing': tmp_path / 'nothing', 'empty': empty, 'empty file':
            empty / 'empty_0.mcap', 'not mcap': text, 'truncated': cut,
            'empty folder': tmp_path / 'empty-folder'}


@pytest.mark.parametrize('case, needle', [
    ('missing', 'does not exist'), ('empty', 'empty'), ('empty file', 'empty'),
    ('not mcap', 'not an MCAP file'), ('truncated', '--salvage'),
    ('empty folder', 'no .mcap file')])
@pytest.mark.parametrize('command', ['relearn', 'bag info', 'replay'])
def test_every_bad_bag_is_a_one_line_error_with_exit_code_2(bad_bags, case, needle,
                                                            command):
    if case == 'empty folder':
        bad_bags[case].mkdir()
    if command == 'bag info' and case == 'truncated':
        needle = 'repair'
    out = ginko(*command.split(), str(bad_bags[case]))
    _one_line_error(out, needle)


def test_salvage_relearns_the_complete_chunks_of_a_truncated_bag(bad_bags, typestore):
    from ginko_bag.reader import BagReader
    from ginko_lab.relearn import relearn_from_messages

    cut = bad_bags['truncated']
    out = ginko('relearn', str(cut), '--salvage', '--out', str(cut.parent / 's'),
                '--no-pictures')
    assert out.returncode == 0, out.stderr
    readable = list(BagReader(cut, salvage=True).messages())
    expected = relearn_from_messages(readable)
    summary = json.loads((cut.parent / 's' / 'summary.json').read_text())
    assert summary['truncated'] and not summary['bulk_read']
    assert 0 < summary['experiences'] == expected.experiences
    assert RegionMemory.load(cut.parent / 's' / 'memory.json').to_dict() == \
        expected.memory.to_dict()
    assert 'truncated' in out.stdout


# -- the bulk reader ----------------------------------------------------------------------------


def test_bulk_column_read_gives_exactly_the_messages_of_the_bag_reader(bag_of_recording):
    """The bulk read_columns against BagReader.messages: bytes, times and order."""
    code = """
import sys
from pathlib import Path
import numpy as np
from ginko_bag.reader import BagReader
from ginko_lab.bag_columns import open_bag, read_columns
from ginko_lab.topics import TOPICS
reader = BagReader(Path(sys.argv[1]))
columns = read_columns(open_bag(Path(sys.argv[1])), TOPICS)
assert columns is not None
for topic in TOPICS:
    expected = [m for m in reader.messages(topics=[topic])]
    got = columns.get(topic)
    if not expected:
        assert got is None, topic
        continue
    assert [m.data for m in expected] == list(got.messages), topic
    assert [m.log_time for m in expected] == got.log_times.tolist(), topic
    assert np.all(np.diff(got.places) > 0), topic
every = list(reader.messages(topics=TOPICS))
merged = sorted((p, t) for t, c in columns.items() for p in c.places.tolist())
assert [t for _, t in merged] == [m.topic for m in every]
print('ok')
"""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(streams.REPO / 'scripts'), os.environ.get('PYTHONPATH', '')]))
    out = subprocess.run([sys.executable, '-c', code, str(bag_of_recording)], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr


# -- bag info and repair -------------------------------------------------------------------------


def test_bag_info_prints_what_ros2_bag_info_prints(bag_of_recording):
    for path in (bag_of_recording, bag_of_recording.parent):  # the bag, or its run folder
        out = ginko('bag', 'info', str(path))
        assert out.returncode == 0, out.stderr
        lines = out.stdout.split('\n')
        assert lines[0] == '' and lines[1] == 'Files:             bag_0.mcap'
        assert lines[3] == 'Storage id:        mcap' and lines[4] == 'ROS Distro:        jazzy'
        assert any('Topic: /ginko/configuration | Type: ginko_msgs/msg/Configuration | Count: '
                   in line for line in lines)
        assert any(line.startswith('Messages:          ') for line in lines)


def test_bag_repair_says_how_many_messages_it_saved_and_the_result_relearns(bad_bags):
    from ginko_bag.reader import BagReader

    cut = bad_bags['truncated']
    readable = sum(1 for _ in BagReader(cut, salvage=True).messages())
    copy = cut.parent / 'copy'
    shutil.copytree(cut, copy)
    out = ginko('bag', 'repair', str(copy), '--out', str(cut.parent / 'mended'))
    assert out.returncode == 0, out.stderr
    assert f'saved {readable} messages' in out.stdout
    assert (copy / 'cut_0.mcap').read_bytes() == (cut / 'cut_0.mcap').read_bytes()  # untouched
    assert (cut.parent / 'mended' / 'metadata.yaml').is_file()
    out = ginko('bag', 'repair', str(copy))  # in place
    assert out.returncode == 0 and f'saved {readable} messages' in out.stdout, out.stderr
    assert ginko('bag', 'info', str(copy)).returncode == 0
    out = ginko('relearn', str(copy), '--out', str(cut.parent / 'r'), '--no-pictures')
    assert out.returncode == 0, out.stderr
    _one_line_error(ginko('bag', 'repair', str(cut.parent / 'nothing')), 'does not exist')
    _one_line_error(ginko('bag', 'repair', str(bad_bags['not mcap'])), 'not an MCAP')
    _one_line_error(ginko('bag', 'repair', str(copy), '--out', str(cut.parent / 'mended')),
                    'not an empty folder')
