"""Hostile files cannot run code and are refused with a clear error; commands write only into
the folder they are given.

Every hostile file here would create a sentinel file if its content were executed (a YAML
``!!python/...`` tag, a pickled object whose ``__reduce__`` runs ``touch``). Library loaders
must raise the package's error (one line, naming the file); commands must exit with code 2 and
one error line; nodes must exit with code 2 and say why.
"""
from __future__ import annotations

import copy
import json
import os
import pickle
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import processes, streams
from helpers.cli import ginko

REPO = Path(__file__).resolve().parents[2]
INITIAL_MODEL = REPO / 'ginko_learner' / 'config' / 'initial_model.yaml'
TAGS = {
    'apply_os_system': '!!python/object/apply:os.system ["touch {s}"]',
    'new_os_system': '!!python/object/new:os.system ["touch {s}"]',
    'apply_subprocess': '!!python/object/apply:subprocess.call [["touch", "{s}"]]',
    'name': '!!python/name:os.system',
    'module': '!!python/module:os',
}
GOOD_LINE = ('{"episode":0,"step":1,"action":"move_up","before":[1.0,1.0],'
             '"after":[1.0,1.2]}')


@pytest.fixture
def sentinel(tmp_path: Path) -> Path:
    """The file a hostile payload would create; checked absent after each test."""
    path = tmp_path / 'SENTINEL'
    yield path
    assert not path.exists(), 'a hostile file ran code'


def tag(name: str, sentinel: Path) -> str:
    return TAGS[name].format(s=sentinel)


def one_line(message: str) -> str:
    assert message and '\n' not in message.strip(), message
    return message


def one_line_error(out: subprocess.CompletedProcess, command: str, *needles: str) -> str:
    """Exit code 2 and exactly one line on stderr, ``ginko <command>: ...``."""
    assert out.returncode == 2, (out.returncode, out.stdout[-2000:], out.stderr[-2000:])
    text = out.stderr.strip()
    assert 'Traceback' not in out.stderr, out.stderr[-3000:]
    assert text and '\n' not in text, out.stderr
    assert text.startswith(f'ginko {command}: '), text
    for needle in needles:
        assert needle in text, text
    return text


class Evil:
    """Unpickling this runs ``touch SENTINEL``."""

    def __init__(self, sentinel: Path) -> None:
        self.sentinel = str(sentinel)

    def __reduce__(self):
        return (os.system, (f'touch {self.sentinel}',))


# -- the sources use data-only loaders --------------------------------------------------------

UNSAFE = [
    (re.compile(r'\byaml\.(unsafe_load|full_load|load_all|load)\s*\('), 'yaml loader other '
     'than safe_load'),
    (re.compile(r'Loader\s*=\s*(yaml\.)?(Unsafe|Full)?Loader\b'), 'a yaml Loader that builds '
     'Python objects'),
    (re.compile(r'\b(c?[Pp]ickle|dill|marshal|shelve|joblib)\.loads?\s*\('), 'unpickling'),
    (re.compile(r'allow_pickle\s*=\s*True'), 'np.load with allow_pickle=True'),
    (re.compile(r'(?<![\w.])(eval|exec)\s*\('), 'eval/exec'),
]


def _sources() -> list[Path]:
    files = []
    for package in ('ginko_msgs', 'ginko_ros', 'ginko_sim', 'ginko_learner', 'ginko_planner',
                    'ginko_monitor', 'ginko_bag', 'ginko_commander', 'ginko_lab'):
        files += sorted((REPO / package).glob(f'{package}/**/*.py'))
    files += sorted((REPO / 'scripts' / 'ginko_cli').glob('*.py'))
    files += sorted((REPO / 'bench').glob('*.py'))
    return files


def test_the_sources_load_files_with_data_only_loaders():
    sources = _sources()
    assert len(sources) > 30
    found = []
    np_loads = 0
    for path in sources:
        for number, line in enumerate(path.read_text(encoding='utf-8').splitlines(), 1):
            code = line.split('#', 1)[0]
            for pattern, what in UNSAFE:
                if pattern.search(code):
                    found.append(f'{path.relative_to(REPO)}:{number}: {what}: {line.strip()}')
            if re.search(r'\bnp\.load\s*\(', code):
                np_loads += 1
                if 'allow_pickle=False' not in code:
                    found.append(f'{path.relative_to(REPO)}:{number}: np.load without '
                                 f'allow_pickle=False: {line.strip()}')
    assert not found, '\n'.join(found)
    assert np_loads >= 1  # the region memory's .npz loader is checked above


# -- YAML: worlds, initial models, params files -------------------------------------------------


def _world_texts(payload: str) -> dict[str, str]:
    return {
        'document': payload + '\n',
        'value': f'name: {payload}\nroom: {{lower: [0, 0], upper: [10, 10]}}\n',
        'nested': ('name: evil\nroom: {lower: [0, 0], upper: [10, 10]}\n'
                   f'obstacles:\n  - {payload}\n'),
        'key': f'? {payload}\n: 1\n',
    }


@pytest.mark.parametrize('tag_name', sorted(TAGS))
def test_world_files_with_python_tags_are_refused(tmp_path, sentinel, tag_name):
    from ginko_sim.errors import WorldFileError
    from ginko_sim.world import load_world

    for where, text in _world_texts(tag(tag_name, sentinel)).items():
        path = tmp_path / f'world-{where}.yaml'
        path.write_text(text)
        with pytest.raises(WorldFileError) as info:
            load_world(str(path))
        message = one_line(str(info.value))
        assert str(path) in message and 'not valid YAML' in message, (where, message)


@pytest.mark.parametrize('tag_name', sorted(TAGS))
def test_initial_models_with_python_tags_are_refused(tmp_path, sentinel, tag_name):
    from ginko_learner.errors import ModelFileError
    from ginko_learner.initial_model import load_initial_model

    payload = tag(tag_name, sentinel)
    for where, text in {'document': payload + '\n', 'sensors': f'sensors: {payload}\n',
                        'action': f'sensors: [x, y]\nactions:\n  move_up: {payload}\n'}.items():
        path = tmp_path / f'initial-{where}.yaml'
        path.write_text(text)
        with pytest.raises(ModelFileError) as info:
            load_initial_model(path)
        message = one_line(str(info.value))
        assert str(path) in message and 'not valid YAML' in message, (where, message)


def _hostile_params(tmp_path: Path, sentinel: Path, tag_name: str = 'apply_os_system') -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text('ginko_planner:\n  ros__parameters:\n'
                    f'    max_depth: {tag(tag_name, sentinel)}\n')
    return path


@pytest.mark.parametrize('tag_name', sorted(TAGS))
def test_a_session_refuses_a_params_file_with_python_tags(tmp_path, sentinel, tag_name):
    from ginko_commander.session import GinkoSession, SessionError

    params = _hostile_params(tmp_path, sentinel, tag_name)
    with pytest.raises(SessionError) as info:
        GinkoSession(out=tmp_path / 'run', params=params)
    message = one_line(str(info.value))
    assert str(params) in message and 'not valid YAML' in message, message
    assert not (tmp_path / 'run').exists()


def test_up_refuses_a_params_file_with_python_tags(tmp_path, sentinel, ros_env, ros_domain):
    params = _hostile_params(tmp_path, sentinel)
    out = ginko('up', '--params', str(params), '--out', str(tmp_path / 'run'), '--domain',
                str(ros_domain), '--no-record', env=ros_env, timeout=120)
    one_line_error(out, 'up', str(params), 'not valid YAML')
    assert not (tmp_path / 'run').exists()  # refused before anything started or was written


@pytest.mark.ros
def test_sim_node_refuses_a_world_with_python_tags(tmp_path, sentinel, ros_env, python):
    world = tmp_path / 'world.yaml'
    world.write_text(_world_texts(tag('apply_os_system', sentinel))['value'])
    out = subprocess.run([python, '-m', 'ginko_sim.sim_node', '--ros-args', '-p',
                          f'world:={world}'], env=ros_env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2, (out.returncode, out.stderr[-3000:])
    assert 'Traceback' not in out.stderr and 'not valid YAML' in out.stderr, out.stderr


@pytest.mark.ros
def test_up_refuses_a_world_with_python_tags_and_stops_every_node(tmp_path, sentinel, ros_env,
                                                                 ros_domain):
    world = tmp_path / 'world.yaml'
    world.write_text(_world_texts(tag('apply_os_system', sentinel))['value'])
    out = ginko('up', '--world', str(world), '--out', str(tmp_path / 'run'), '--domain',
                str(ros_domain), '--no-record', env=ros_env, timeout=180)
    assert out.returncode == 2, (out.returncode, out.stdout[-3000:], out.stderr[-3000:])
    assert 'Traceback' not in out.stdout + out.stderr, out.stdout + out.stderr
    assert 'ginko_sim exited with code 2' in out.stdout + out.stderr
    assert 'not valid YAML' in out.stdout + out.stderr
    session = json.loads((tmp_path / 'run' / 'session.json').read_text())
    for name, node in session['nodes'].items():
        assert not processes.alive(node['pid']), f'{name} (pid {node["pid"]}) still runs'


# -- the learner's journal ----------------------------------------------------------------------

ODD_LINES = {
    'python_tag': '!!python/object/apply:os.system ["touch {s}"]',
    'infinite_episode': '{"episode":1e999,"step":1,"action":"move_up","before":[1.0,1.0],'
                        '"after":[1.0,1.2]}',
    'nan_step': '{"episode":0,"step":NaN,"action":"move_up","before":[1.0,1.0],'
                '"after":[1.0,1.2]}',
    'nan_value': '{"episode":0,"step":1,"action":"move_up","before":[NaN,1.0],'
                 '"after":[1.0,1.2]}',
    'infinite_value': '{"episode":0,"step":1,"action":"move_up","before":[1e999,1.0],'
                      '"after":[1.0,1.2]}',
    'unequal_lengths': '{"episode":0,"step":1,"action":"move_up","before":[1.0,1.0],'
                       '"after":[1.0]}',
    'missing_key': '{"episode":0,"step":1,"before":[1.0,1.0],"after":[1.0,1.2]}',
    'digits_4301': '{"episode":' + '9' * 4301 + ',"step":1,"action":"move_up",'
                   '"before":[1.0,1.0],"after":[1.0,1.2]}',
    'deep_array': '[' * 100_000 + ']' * 100_000,
    'deep_in_object': '{"episode":0,"step":1,"action":"move_up","before":' + '[' * 100_000 +
                      ']' * 100_000 + ',"after":[1.0,1.2]}',
    'deep_relearn': '{"relearn":' + '[' * 100_000 + ']' * 100_000 + '}',
    'a_list': '[1, 2, 3]',
    'a_string': '"move_up"',
    'null': 'null',
    'relearn_not_a_mapping': '{"relearn": [1, 2]}',
    'relearn_not_strings': '{"relearn": {"boundary": 5}}',
    'not_json': 'episode=0 step=1',
}


def _journal(folder: Path, odd: bytes) -> Path:
    path = folder / 'memory' / 'experiences.jsonl'
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(GOOD_LINE.encode() + b'\n' + odd + b'\n' + GOOD_LINE.encode() + b'\n')
    return path


def _odd_journals(tmp_path: Path, sentinel: Path) -> dict[str, Path]:
    journals = {name: _journal(tmp_path / name, line.replace('{s}', str(sentinel)).encode())
                for name, line in ODD_LINES.items()}
    journals['not_utf8'] = _journal(tmp_path / 'not_utf8',
                                    b'{"episode":0,"step":1,"action":"move_\xff\xfe"}')
    return journals


def test_journals_with_odd_lines_are_refused_naming_the_line(tmp_path, sentinel):
    from ginko_learner.errors import GinkoError, ModelFileError
    from ginko_learner.journal import read_journal
    from ginko_learner.replay import memory_from_parameters, replay_journal

    failures = []
    for name, path in _odd_journals(tmp_path, sentinel).items():
        for what, read in (('read_journal', lambda: list(read_journal(path))),
                           ('replay_journal', lambda: replay_journal(memory_from_parameters(
                               {'initial_model': str(INITIAL_MODEL)}), path))):
            try:
                read()
            except ModelFileError as err:
                message = str(err)
                if f'{path}:2' not in message or '\n' in message:
                    failures.append(f'{name}/{what}: unclear message {message!r}')
            except GinkoError as err:
                failures.append(f'{name}/{what}: {type(err).__name__} instead of '
                                f'ModelFileError: {err}')
            except Exception as err:  # noqa: BLE001 - what this test looks for
                failures.append(f'{name}/{what}: {type(err).__name__} escaped: {err}'[:300])
            else:
                failures.append(f'{name}/{what}: accepted')
    assert not failures, '\n'.join(failures)


def test_journal_entries_the_memory_cannot_take_are_refused_by_the_replay(tmp_path):
    from ginko_learner.errors import GinkoError
    from ginko_learner.journal import read_journal
    from ginko_learner.replay import memory_from_parameters, replay_journal

    for name, line in {
            'unknown_action': '{"episode":0,"step":1,"action":"fly","before":[1.0,1.0],'
                              '"after":[1.0,1.2]}',
            'three_sensors': '{"episode":0,"step":1,"action":"move_up","before":[1.0,1.0,1.0],'
                             '"after":[1.0,1.2,1.0]}',
            'unknown_strategy': '{"relearn": {"boundary": "wide"}}'}.items():
        path = _journal(tmp_path / name, line.encode())
        assert len(list(read_journal(path))) == 3  # well-formed lines
        with pytest.raises(GinkoError) as info:
            replay_journal(memory_from_parameters({'initial_model': str(INITIAL_MODEL)}), path)
        one_line(str(info.value))


def test_a_journal_still_reads_every_complete_line_and_skips_a_partial_last_one(tmp_path):
    from ginko_learner.experience import Experience
    from ginko_learner.journal import ExperienceJournal, read_journal

    path = tmp_path / 'memory' / 'experiences.jsonl'
    journal = ExperienceJournal(path)
    for step in range(1, 4):
        journal.append(Experience(0, step, 'move_up', (1.0, 0.1 * step), (1.0, 0.1 * step + 0.2)))
    journal.append_relearn({'boundary': 'liberal'})
    journal.close()
    with path.open('ab') as f:
        f.write(GOOD_LINE.replace('"step":1', '"step":9').encode() + b'\r\n')  # CRLF: fine
        f.write(b'{"episode":0,"step":10,"act')  # killed mid-write
    entries = list(read_journal(path))
    assert [e.step for e in entries if not isinstance(e, dict)] == [1, 2, 3, 9]
    assert entries[3] == {'relearn': {'boundary': 'liberal'}}
    assert entries[0].before == (1.0, 0.1) and entries[0].after == (1.0, 0.1 + 0.2)


@pytest.mark.ros
def test_learner_node_refuses_a_hostile_journal_and_a_hostile_initial_model(
        tmp_path, sentinel, ros_env, python):
    journals = _odd_journals(tmp_path, sentinel)
    for name in ('infinite_episode', 'deep_array', 'not_utf8', 'python_tag'):
        run_dir = journals[name].parents[1]
        out = subprocess.run([python, '-m', 'ginko_learner.learner_node', '--ros-args', '-p',
                              f'run_dir:={run_dir}'], env=ros_env, capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 2, (name, out.returncode, out.stderr[-3000:])
        assert 'Traceback' not in out.stderr, (name, out.stderr[-3000:])
        assert f'learner_node: {journals[name]}:2: not a journal line' in out.stderr, \
            (name, out.stderr)
    model = tmp_path / 'initial.yaml'
    model.write_text(f'sensors: {tag("apply_os_system", sentinel)}\n')
    out = subprocess.run([python, '-m', 'ginko_learner.learner_node', '--ros-args', '-p',
                          f'initial_model:={model}'], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2, (out.returncode, out.stderr[-3000:])
    assert 'Traceback' not in out.stderr and 'not valid YAML' in out.stderr, out.stderr


def test_report_refuses_a_run_whose_journal_has_odd_lines(tmp_path, sentinel, bag_kit):
    run = bag_kit.write_offline_run(tmp_path / 'run', steps=200)
    journal = run / 'memory' / 'experiences.jsonl'
    for name in ('infinite_episode', 'deep_in_object', 'python_tag'):
        shutil.copy(journal, tmp_path / 'journal.orig')
        with journal.open('ab') as f:
            f.write(ODD_LINES[name].replace('{s}', str(sentinel)).encode() + b'\n')
        out = ginko('report', str(run), '--no-plans', '--out', str(tmp_path / 'out'))
        one_line_error(out, 'report', 'not a journal line')
        shutil.copy(tmp_path / 'journal.orig', journal)
    assert not (tmp_path / 'out').exists()


# -- region memories: .npz, .npy, pickles, JSON ------------------------------------------------


def test_region_memory_files_with_pickles_or_odd_content_are_refused(tmp_path, sentinel):
    from ginko_learner.errors import ModelFileError
    from ginko_learner.memory import RegionMemory
    from ginko_learner.replay import memory_from_parameters

    evil = np.array([Evil(sentinel)], dtype=object)
    meta = np.frombuffer(json.dumps({'actions': [{}]}).encode(), dtype=np.uint8)
    files = {}
    np.savez(tmp_path / 'object_meta.npz', meta=evil)
    np.savez(tmp_path / 'object_configs.npz', meta=meta, configs_0=evil, changes_0=evil,
             labels_0=evil)
    np.save(tmp_path / 'object.npy', evil, allow_pickle=True)
    (tmp_path / 'memory.pickle').write_bytes(pickle.dumps(Evil(sentinel)))
    (tmp_path / 'pickle.json').write_bytes(pickle.dumps(Evil(sentinel)))
    (tmp_path / 'deep.json').write_text('{"x": ' + '[' * 100_000 + ']' * 100_000 + '}')
    (tmp_path / 'nan.json').write_text('{"format": "ginko_region_memory", "dead_band": NaN}')
    (tmp_path / 'tag.json').write_text(tag('apply_os_system', sentinel))
    (tmp_path / 'list.json').write_text('[]')
    (tmp_path / 'empty.npz').write_bytes(b'PK\x03\x04' + b'\0' * 100)
    # A real memory with its arrays swapped for a pickled object array.
    memory = memory_from_parameters({'initial_model': str(INITIAL_MODEL)})
    memory.observe((1.0, 1.0), 'move_up', (1.0, 1.2))
    memory.save(tmp_path / 'real.npz')
    with np.load(tmp_path / 'real.npz', allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays['configs_0'] = evil
    np.savez(tmp_path / 'real_with_object.npz', **arrays)
    assert RegionMemory.load(tmp_path / 'real.npz').to_dict() == memory.to_dict()
    for path in sorted(tmp_path.iterdir()):
        if path.name in ('real.npz', 'SENTINEL'):
            continue
        files[path.name] = path
        with pytest.raises(ModelFileError) as info:
            RegionMemory.load(path)
        message = one_line(str(info.value))
        assert str(path) in message or 'region memory' in message, message
    assert len(files) == 11, sorted(files)


# -- relearn and bag: hostile parameters, bags and metadata ------------------------------------


def _bag(bag_kit, folder: Path, parameters: dict | None = None) -> Path:
    """A run folder <folder>/bag of the small recording, its learner parameters replaced."""
    stream = list(bag_kit.recording.stream)
    if parameters is not None:
        first = stream[0]
        assert first[0] == streams.PARAMETERS_TOPIC
        recorded = streams.String(json.dumps(parameters))
        stream = [(streams.PARAMETERS_TOPIC, recorded, first[2])] + [
            s for s in stream[1:] if s[0] != streams.PARAMETERS_TOPIC]
    return streams.write_bag(folder / 'bag', bag_kit.store, stream, world=True)


def test_relearn_refuses_a_params_file_with_python_tags(tmp_path, sentinel, bag_kit):
    bag = _bag(bag_kit, tmp_path / 'run')
    params = tmp_path / 'learner.yaml'
    params.write_text('ginko_learner:\n  ros__parameters:\n'
                      f'    boundary: {tag("apply_os_system", sentinel)}\n')
    out = ginko('relearn', str(bag), '--params', str(params), '--out', str(tmp_path / 'out'))
    one_line_error(out, 'relearn', str(params))
    assert not (tmp_path / 'out').exists()


def test_relearn_refuses_bags_whose_recorded_parameters_are_hostile(tmp_path, sentinel,
                                                                    bag_kit):
    good = streams.learner_parameters()
    initial_yaml = tmp_path / 'initial.yaml'
    initial_yaml.write_text(f'sensors: {tag("apply_os_system", sentinel)}\n')
    escape = copy.deepcopy(good['initial_model'])
    escape['actions']['../../escape'] = {'x': 1}
    tagged = copy.deepcopy(good['initial_model'])
    tagged['actions']['move_up'] = tag('apply_os_system', sentinel)
    cases = {
        'initial_model_file_with_a_python_tag': dict(good, initial_model=str(initial_yaml)),
        'action_name_leaving_the_out_folder': dict(good, initial_model=escape),
        'action_given_as_a_python_tag_string': dict(good, initial_model=tagged),
        'dead_band_of_strings': dict(good, dead_band=['1e-6', tag('name', sentinel)]),
    }
    for name, parameters in cases.items():
        bag = _bag(bag_kit, tmp_path / name, parameters)
        out = ginko('relearn', str(bag), '--out', str(tmp_path / name / 'out'))
        one_line_error(out, 'relearn', 'learner parameters')
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == ['bag'], name
    assert not list(tmp_path.glob('**/*escape*'))


def test_bag_info_refuses_metadata_with_python_tags(tmp_path, sentinel, bag_kit):
    bag = _bag(bag_kit, tmp_path / 'run')
    metadata = bag / 'metadata.yaml'
    metadata.write_text(metadata.read_text().replace(
        'rosbag2_bagfile_information:',
        f'rosbag2_bagfile_information: {tag("apply_os_system", sentinel)}\nx:', 1))
    out = ginko('bag', 'info', str(bag))
    one_line_error(out, 'bag', 'metadata.yaml')


# -- commands write only where they are told ----------------------------------------------------


def _snapshot(root: Path, skip: tuple[Path, ...] = ()) -> dict[str, tuple]:
    """Every file and folder under root: (kind, size, mtime_ns, link target)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        dirnames[:] = [d for d in dirnames if here / d not in skip]
        for name in dirnames + filenames:
            path = here / name
            st = path.lstat()
            out[str(path.relative_to(root))] = (
                'link' if path.is_symlink() else 'dir' if path.is_dir() else 'file',
                0 if path.is_dir() else st.st_size, st.st_mtime_ns,
                os.readlink(path) if path.is_symlink() else None)
    return out


def _isolated_env(tmp_path: Path) -> tuple[dict, Path]:
    """HOME and the working folder fresh and empty (both checked), matplotlib's cache apart."""
    home, cwd, mpl = tmp_path / 'home', tmp_path / 'cwd', tmp_path / 'mplconfig'
    for folder in (home, cwd, mpl):
        folder.mkdir()
    env = dict(os.environ, HOME=str(home), MPLCONFIGDIR=str(mpl), MPLBACKEND='Agg')
    return env, cwd


def _changed(before: dict, after: dict) -> list[str]:
    return sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))


def test_relearn_writes_only_into_its_out_folder(tmp_path, bag_kit):
    bag = _bag(bag_kit, tmp_path / 'run')
    out_dir = tmp_path / 'elsewhere' / 'out'
    env, cwd = _isolated_env(tmp_path)
    before = _snapshot(tmp_path, skip=(tmp_path / 'mplconfig',))
    out = ginko('relearn', str(bag), '--out', str(out_dir), cwd=cwd, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    after = _snapshot(tmp_path, skip=(tmp_path / 'mplconfig',))
    changed = _changed(before, after)
    outside = [c for c in changed if not c.startswith('elsewhere')]
    assert not outside, outside
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(
        ['memory.json', 'model.json', 'summary.json'] +
        [f'regions-{a}.png' for a in ('move_down', 'move_left', 'move_right', 'move_up')])


def test_relearn_refuses_to_write_through_a_symlink_in_its_out_folder(tmp_path, bag_kit):
    bag = _bag(bag_kit, tmp_path / 'run')
    out_dir = tmp_path / 'out'
    out_dir.mkdir()
    victim = tmp_path / 'victim.json'
    victim.write_text('keep me\n')
    (out_dir / 'summary.json').symlink_to(victim)
    out = ginko('relearn', str(bag), '--out', str(out_dir), '--no-pictures')
    one_line_error(out, 'relearn', 'summary.json')
    assert victim.read_text() == 'keep me\n'


def test_report_writes_only_into_its_out_folder(tmp_path, bag_kit):
    run = bag_kit.write_offline_run(tmp_path / 'run', steps=300)
    out_dir = tmp_path / 'elsewhere' / 'out'
    env, cwd = _isolated_env(tmp_path)
    before = _snapshot(tmp_path, skip=(tmp_path / 'mplconfig',))
    out = ginko('report', str(run), '--no-plans', '--out', str(out_dir), cwd=cwd, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    after = _snapshot(tmp_path, skip=(tmp_path / 'mplconfig',))
    outside = [c for c in _changed(before, after) if not c.startswith('elsewhere')]
    assert not outside, outside  # the run folder (the default --out) included
    names = {p.name for p in out_dir.iterdir()}
    assert {'report.md', 'report.json'} <= names, names


def test_report_does_not_write_through_symlinks_in_its_out_folder(tmp_path, bag_kit):
    run = bag_kit.write_offline_run(tmp_path / 'run', steps=300)
    out_dir = tmp_path / 'out'
    out_dir.mkdir()
    victims = {}
    for name in ('report.md', 'report.json', 'regions.png'):
        victim = tmp_path / f'victim-{name}'
        victim.write_text('keep me\n')
        (out_dir / name).symlink_to(victim)
        victims[name] = victim
    out = ginko('report', str(run), '--no-plans', '--out', str(out_dir))
    overwritten = [name for name, victim in victims.items()
                   if victim.read_text(errors='replace') != 'keep me\n']
    assert not overwritten, (f'report wrote through symlinks in --out to files outside it: '
                             f'{overwritten} (exit code {out.returncode})')
    if out.returncode != 0:
        one_line_error(out, 'report')


def test_bag_repair_with_out_leaves_the_damaged_bag_untouched(tmp_path, bag_kit):
    bag = _bag(bag_kit, tmp_path / 'run')
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])  # a recorder killed mid-write
    (bag / 'metadata.yaml').unlink()
    env, cwd = _isolated_env(tmp_path)
    skip = (tmp_path / 'mplconfig',)
    before = _snapshot(tmp_path, skip=skip)
    contents = {p.name: p.read_bytes() for p in bag.iterdir()}
    repaired = tmp_path / 'repaired'
    out = ginko('bag', 'repair', str(bag), '--out', str(repaired), cwd=cwd, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == contents
    outside = [c for c in _changed(before, _snapshot(tmp_path, skip=skip))
               if not c.startswith('repaired')]
    assert not outside, outside
    assert (repaired / 'metadata.yaml').is_file() and list(repaired.glob('*.mcap'))
    info = ginko('bag', 'info', str(repaired))
    assert info.returncode == 0, info.stderr

