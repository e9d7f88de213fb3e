"""World files: the paper's default world is a contract, and every bad key is named."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from ginko_sim.errors import WorldFileError
from ginko_sim.world import (Rect, World, available_worlds, load_world, resolve_world,
                             worlds_directory)

DEFAULT_YAML = Path(__file__).resolve().parents[2] / 'ginko_sim' / 'worlds' / 'default.yaml'


def default_dict() -> dict[str, Any]:
    return yaml.safe_load(DEFAULT_YAML.read_text())


def test_default_world_is_the_papers_experiment() -> None:
    world = load_world('default')
    assert world.name == 'default'
    assert world.room == Rect((0.0, 0.0), (10.0, 10.0))
    assert [(o.name, o.rect) for o in world.obstacles] == [
        ('A', Rect((3.0, 0.0), (4.0, 6.0))), ('B', Rect((6.0, 4.0), (7.0, 10.0)))]
    assert world.robot_radius == 0.25
    assert world.start == (1.0, 1.0)
    assert world.sensor_names == ('x', 'y')
    assert [(a.name, a.axis, a.sign) for a in world.actions] == [
        ('move_left', 0, -1), ('move_right', 0, 1), ('move_up', 1, 1), ('move_down', 1, -1)]
    assert world.step_size == 0.2
    assert not world.has_noise
    assert world.slip_patches == ()


def test_shipped_worlds_are_default_noisy_ranges_and_diffdrive() -> None:
    assert {'default', 'noisy', 'ranges', 'diffdrive'} <= set(available_worlds())
    assert worlds_directory().is_dir()


def test_noisy_world_has_noise_and_oil_on_the_default_geometry() -> None:
    noisy, default = load_world('noisy'), load_world('default')
    assert noisy.obstacles == default.obstacles and noisy.room == default.room
    assert noisy.has_noise
    assert noisy.slip_patches


def test_ranges_world_adds_four_range_sensors() -> None:
    world = load_world('ranges')
    assert world.sensor_names == ('x', 'y', 'range_east', 'range_west', 'range_north',
                                  'range_south')
    ranges = {s.name: (s.axis, s.sign) for s in world.sensors if s.kind == 'range'}
    assert ranges == {'range_east': (0, 1), 'range_west': (0, -1), 'range_north': (1, 1),
                      'range_south': (1, -1)}


def test_resolve_world_accepts_a_name_or_a_path(tmp_path: Path) -> None:
    assert resolve_world('default').name == 'default.yaml'
    copy_path = tmp_path / 'mine.yaml'
    copy_path.write_text(DEFAULT_YAML.read_text())
    assert resolve_world(str(copy_path)) == copy_path
    assert load_world(copy_path).source == str(copy_path)


def test_unknown_world_name_lists_the_shipped_worlds() -> None:
    with pytest.raises(WorldFileError, match=r"'nowhere'.*default"):
        load_world('nowhere')


def test_missing_world_file_raises_world_file_error(tmp_path: Path) -> None:
    with pytest.raises(WorldFileError, match='does not exist'):
        load_world(tmp_path / 'absent.yaml')


def test_invalid_yaml_raises_world_file_error_on_one_line(tmp_path: Path) -> None:
    path = tmp_path / 'broken.yaml'
    path.write_text('name: [unclosed\nroom: {\n')
    with pytest.raises(WorldFileError, match='not valid YAML') as info:
        load_world(path)
    assert '\n' not in str(info.value)


def test_world_file_is_read_with_safe_load(tmp_path: Path) -> None:
    path = tmp_path / 'evil.yaml'
    path.write_text("name: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(WorldFileError, match='not valid YAML'):
        load_world(path)


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A mutation setting a dotted/indexed key of the default world's dict."""
    def mutate(data: dict[str, Any]) -> None:
        keys: list[Any] = []
        for part in path.split('.'):
            if '[' in part:
                name, index = part[:-1].split('[')
                keys += [name, int(index)]
            else:
                keys.append(part)
        target: Any = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return mutate


def _append(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        data[key].append(value)
    return mutate


def _delete(key: str) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        del data[key]
    return mutate


BAD_WORLDS = [
    ('name', _set('name', ''), 'name'),
    ('missing room', _delete('room'), 'room'),
    ('room upper too short', _set('room.upper', [10.0]), 'room.upper'),
    ('room inverted', _set('room.lower', [10.0, 0.0]), 'room'),
    ('obstacle bound not a number', _set('obstacles[0].lower', ['a', 0.0]),
     'obstacles[0].lower[0]'),
    ('obstacle outside room', _set('obstacles[1].upper', [7.0, 11.0]), 'obstacles[1]'),
    ('duplicate obstacle', _set('obstacles[1].name', 'A'), 'obstacles[1].name'),
    ('obstacle inverted', _set('obstacles[0].upper', [2.0, 6.0]), 'obstacles[0]'),
    ('negative radius', _set('robot.radius', -0.25), 'robot.radius'),
    ('boolean radius', _set('robot.radius', True), 'robot.radius'),
    ('huge radius', _set('robot.radius', 6.0), 'robot.radius'),
    ('start in obstacle', _set('robot.start', [3.5, 1.0]), 'robot.start'),
    ('start outside room', _set('robot.start', [0.1, 1.0]), 'robot.start'),
    ('start NaN', _set('robot.start', [math.nan, 1.0]), 'robot.start[0]'),
    ('unknown robot key', _set('robot.speed', 3), 'robot.speed'),
    ('no actions', _set('actions', {}), 'actions'),
    ('bad axis', _set('actions.move_left.axis', 'z'), 'actions.move_left.axis'),
    ('bad sign', _set('actions.move_left.sign', 2), 'actions.move_left.sign'),
    ('zero step', _set('step_size', 0), 'step_size'),
    ('text step', _set('step_size', 'big'), 'step_size'),
    ('infinite step', _set('step_size', math.inf), 'step_size'),
    ('bad sensor type', _set('sensors[0].type', 'lidar'), 'sensors[0].type'),
    ('no y sensor', _set('sensors', [{'name': 'x', 'type': 'position', 'axis': 'x'}]),
     'sensors'),
    ('duplicate sensor', _set('sensors[1].name', 'x'), 'sensors[1].name'),
    ('bad range direction',
     _set('sensors', [{'name': 'x', 'type': 'position', 'axis': 'x'},
                      {'name': 'y', 'type': 'position', 'axis': 'y'},
                      {'name': 'r', 'type': 'range', 'direction': 'up'}]),
     'sensors[2].direction'),
    ('noise of unknown sensor', _set('noise', {'z': 0.1}), 'noise.z'),
    ('negative noise', _set('noise', {'x': -0.1}), 'noise.x'),
    ('inverted slip progress',
     _set('slip_patches', [{'name': 'oil', 'lower': [4, 1], 'upper': [6, 3],
                            'progress': [1.0, 0.5]}]), 'slip_patches[0].progress'),
    ('negative drift',
     _set('slip_patches', [{'name': 'oil', 'lower': [4, 1], 'upper': [6, 3],
                            'drift_sigma': -1}]), 'slip_patches[0].drift_sigma'),
    ('negative seed', _set('seed', -1), 'seed'),
    ('unknown top-level key', _set('colour', 'red'), 'colour'),
]


DIFFDRIVE_YAML = DEFAULT_YAML.with_name('diffdrive.yaml')
FORWARD = {'axis': 'heading', 'sign': 1}

BAD_DIFFDRIVE_WORLDS = [
    ('rotate by two', _set('actions.turn_left.rotate', 2), 'actions.turn_left.rotate'),
    ('rotate by true', _set('actions.turn_left.rotate', True), 'actions.turn_left.rotate'),
    ('rotate with an axis', _set('actions.turn_left.axis', 'x'), 'actions.turn_left.axis'),
    ('rotate with a sign', _set('actions.turn_left.sign', 1), 'actions.turn_left.sign'),
    ('unknown action key', _set('actions.forward.speed', 2), 'actions.forward.speed'),
    ('axis theta', _set('actions.forward.axis', 'theta'), 'actions.forward.axis'),
    ('heading sign zero', _set('actions.backward.sign', 0), 'actions.backward.sign'),
    ('no heading sensor', _set('sensors', [{'name': 'x', 'type': 'position', 'axis': 'x'},
                                           {'name': 'y', 'type': 'position', 'axis': 'y'}]),
     'actions.backward.axis'),  # the first in the file: safe_dump sorts the keys
    ('two heading sensors', _append('sensors', {'name': 'compass', 'type': 'heading'}),
     'sensors[3].type'),
    ('heading sensor with an axis', _set('sensors[2].axis', 'x'), 'sensors[2].axis'),
    ('heading sensor with a range', _set('sensors[2].max_range', 3.0), 'sensors[2].max_range'),
    ('heading in degrees', _set('robot.heading', 90), 'robot.heading'),
    ('heading as text', _set('robot.heading', 'north'), 'robot.heading'),
    ('heading NaN', _set('robot.heading', math.nan), 'robot.heading'),
    ('one turn per revolution', _set('turns_per_revolution', 1), 'turns_per_revolution'),
    ('fractional turns', _set('turns_per_revolution', 16.5), 'turns_per_revolution'),
    ('boolean turns', _set('turns_per_revolution', True), 'turns_per_revolution'),
    ('too many turns', _set('turns_per_revolution', 3601), 'turns_per_revolution'),
    ('noise of the heading negative', _set('noise', {'heading': -0.1}), 'noise.heading'),
]

# In a world without a heading sensor, the keys of a turning robot are errors.
HEADING_KEYS_WITHOUT_A_HEADING = [
    ('forward without heading sensor', _set('actions.forward', FORWARD), 'actions.forward.axis'),
    ('rotate without heading sensor', _set('actions.turn', {'rotate': 1}), 'actions.turn.rotate'),
    ('start heading without heading sensor', _set('robot.heading', 0.0), 'robot.heading'),
    ('turns without rotate actions', _set('turns_per_revolution', 8), 'turns_per_revolution'),
]

BAD = ([('default', *case) for case in BAD_WORLDS + HEADING_KEYS_WITHOUT_A_HEADING]
       + [('diffdrive', *case) for case in BAD_DIFFDRIVE_WORLDS])


@pytest.mark.parametrize('base,mutate,key', [(b, m, k) for b, _, m, k in BAD],
                         ids=[f'{b}: {name}' for b, name, _, _ in BAD])
def test_bad_world_value_raises_world_file_error_naming_the_key(
        tmp_path: Path, base: str, mutate: Callable[[dict[str, Any]], None], key: str) -> None:
    data = yaml.safe_load(DEFAULT_YAML.with_name(f'{base}.yaml').read_text())
    mutate(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    message = str(info.value)
    assert f': {key}: ' in message, message
    assert str(path) in message and '\n' not in message


def test_heading_keys_default_to_facing_plus_x_with_sixteen_turns() -> None:
    data = yaml.safe_load(DIFFDRIVE_YAML.read_text())
    del data['robot']['heading'], data['turns_per_revolution']
    world = World.from_dict(data)
    assert world.start_heading == 0.0 and world.turns_per_revolution == 16
    data['robot']['heading'] = math.pi  # reads as -pi
    assert World.from_dict(data).start_heading == -math.pi
    data['actions'] = {'forward': FORWARD}  # a heading sensor without turns: it keeps facing
    assert World.from_dict(data).start_heading == -math.pi
    default = load_world('default')
    assert not default.has_heading and default.start_heading == 0.0


@pytest.mark.parametrize('text,expected', [('', 'empty'), ('- 1\n- 2\n', 'expected a mapping')])
def test_world_file_must_be_a_mapping(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(WorldFileError, match=expected):
        load_world(path)


def test_world_is_frozen() -> None:
    world = load_world('default')
    with pytest.raises(AttributeError):
        world.step_size = 1.0  # type: ignore[misc]


def test_from_dict_defaults_sensors_noise_and_step() -> None:
    data = default_dict()
    for key in ('sensors', 'step_size', 'seed'):
        data.pop(key)
    world = World.from_dict(data)
    assert world.sensor_names == ('x', 'y') and world.step_size == 0.2 and world.seed == 0



def test_module_examples_run() -> None:
    import doctest

    import ginko_sim.heading
    import ginko_sim.physics
    import ginko_sim.world

    for module in (ginko_sim.world, ginko_sim.physics, ginko_sim.heading):
        assert doctest.testmod(module).failed == 0, module.__name__
