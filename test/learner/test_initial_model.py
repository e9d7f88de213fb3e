"""The inadequate initial model: one all-space region per action with its nominal behaviour."""
from __future__ import annotations

from pathlib import Path

import pytest

from ginko_learner.box import Box
from ginko_learner.errors import ModelFileError, UnknownActionError
from ginko_learner.initial_model import (InitialModel, initial_model_from_dict,
                                         load_initial_model)

CONFIG = Path(__file__).resolve().parents[2] / 'ginko_learner' / 'config'


def test_default_model_moves_right_by_increasing_x_everywhere():
    model = load_initial_model(CONFIG / 'initial_model.yaml')
    assert model.sensors == ('x', 'y')
    assert model.actions == ('move_right', 'move_left', 'move_up', 'move_down')
    assert model.nominal('move_right') == (1, 0)
    assert model.nominal('move_down') == (0, -1)
    regions = model.regions()
    assert all(len(r) == 1 and r[0].box == Box.everything(2) for r in regions.values())
    assert regions['move_left'][0].behaviour == (-1, 0)


def test_range_sensor_model_moves_ranges_with_the_robot():
    model = load_initial_model(CONFIG / 'initial_model_ranges.yaml')
    assert model.sensors == ('x', 'y', 'range_east', 'range_west', 'range_north', 'range_south')
    assert model.nominal('move_right') == (1, 0, -1, 1, 0, 0)
    assert model.nominal('move_left') == (-1, 0, 1, -1, 0, 0)
    assert model.nominal('move_up') == (0, 1, 0, 0, -1, 1)
    assert model.nominal('move_down') == (0, -1, 0, 0, 1, -1)


def test_unnamed_sensors_are_constant_and_round_trip_through_as_dict():
    model = initial_model_from_dict({'sensors': ['x', 'y'], 'actions': {'wait': None,
                                                                        'up': {'y': 1}}})
    assert model.nominal('wait') == (0, 0)
    assert initial_model_from_dict(model.as_dict()) == model


def test_unknown_action_raises_unknown_action():
    with pytest.raises(UnknownActionError):
        load_initial_model(CONFIG / 'initial_model.yaml').nominal('fly')


@pytest.mark.parametrize('data, key', [
    ({'sensors': ['x'], 'actions': {'a': {'x': 1}}, 'extra': 1}, 'extra'),
    ({'actions': {'a': {'x': 1}}}, 'sensors'),
    ({'sensors': ['x']}, 'actions'),
    ({'sensors': [], 'actions': {'a': {}}}, 'sensors'),
    ({'sensors': ['x', 'x'], 'actions': {'a': {}}}, 'sensors'),
    ({'sensors': ['x y'], 'actions': {'a': {}}}, 'sensors[0]'),
    ({'sensors': ['x'], 'actions': {}}, 'actions'),
    ({'sensors': ['x'], 'actions': {'a': {'z': 1}}}, 'actions.a.z'),
    ({'sensors': ['x'], 'actions': {'a': {'x': 2}}}, 'actions.a.x'),
    ({'sensors': ['x'], 'actions': {'a': {'x': True}}}, 'actions.a.x'),
    ({'sensors': ['x'], 'actions': {'a': [1]}}, 'actions.a'),
    (['sensors', 'actions'], 'mapping'),
])
def test_malformed_model_raises_model_file_error_naming_the_bad_key(data, key):
    with pytest.raises(ModelFileError, match=key.replace('[', r'\[').replace(']', r'\]')):
        initial_model_from_dict(data)


def test_missing_or_non_yaml_file_raises_model_file_error(tmp_path):
    with pytest.raises(ModelFileError):
        load_initial_model(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('sensors: [x\nactions: {', encoding='utf-8')
    with pytest.raises(ModelFileError):
        load_initial_model(bad)


def test_hostile_yaml_is_rejected_without_running_code(tmp_path):
    marker = tmp_path / 'pwned'
    hostile = tmp_path / 'hostile.yaml'
    hostile.write_text(f'!!python/object/apply:os.system ["touch {marker}"]\n', encoding='utf-8')
    with pytest.raises(ModelFileError):
        load_initial_model(hostile)
    assert not marker.exists()


def test_initial_model_is_frozen_and_validated():
    model = InitialModel(('x',), ('right',), ((1,),))
    with pytest.raises(AttributeError):
        model.sensors = ('y',)  # type: ignore[misc]
    with pytest.raises(ModelFileError):
        InitialModel(('x',), ('right',), ((1, 0),))
