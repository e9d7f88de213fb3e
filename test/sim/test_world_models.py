"""Each shipped world has an initial model (ginko_learner/config) with its sensors and actions."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from ginko_learner.box import Box
from ginko_learner.initial_model import load_initial_model
from ginko_sim.physics import Simulator
from ginko_sim.world import load_world

CONFIG = Path(__file__).resolve().parents[2] / 'ginko_learner' / 'config'


@pytest.mark.parametrize('world,model', [
    ('default', 'initial_model.yaml'), ('noisy', 'initial_model.yaml'),
    ('ranges', 'initial_model_ranges.yaml'), ('diffdrive', 'initial_model_diffdrive.yaml')])
def test_initial_model_names_the_worlds_sensors_in_order_and_its_actions(world: str,
                                                                          model: str) -> None:
    w, m = load_world(world), load_initial_model(CONFIG / model)
    assert m.sensors == w.sensor_names
    assert sorted(m.actions) == sorted(w.action_names)


@pytest.mark.parametrize('world,model', [
    ('default', 'initial_model.yaml'), ('noisy', 'initial_model.yaml'),
    ('ranges', 'initial_model_ranges.yaml'), ('diffdrive', 'initial_model_diffdrive.yaml'),
    ('/some/where/ranges.yaml', 'initial_model.yaml')])
def test_each_shipped_world_names_its_own_initial_model(world: str, model: str) -> None:
    from ginko_learner.initial_model import initial_model_path_for_world
    assert initial_model_path_for_world(world).name == model


def test_a_session_on_a_world_gives_the_learner_the_worlds_initial_model(tmp_path) -> None:
    """``scripts/ginko run --world ranges`` learns six sensors; a named model still wins."""
    from ginko_commander.session import GinkoSession

    def learner(**kwargs):
        session = GinkoSession(out=tmp_path / 'run', **kwargs)
        return next(n.parameters for n in session.nodes if n.name == 'ginko_learner')

    assert Path(learner(world='ranges')['initial_model']).name == 'initial_model_ranges.yaml'
    assert 'initial_model' not in learner(world='noisy')
    assert learner(world='ranges', overrides={'ginko_learner': {'initial_model': 'mine.yaml'}}
                   )['initial_model'] == 'mine.yaml'
    params = tmp_path / 'params.yaml'
    params.write_text('ginko_learner:\n  ros__parameters:\n    initial_model: mine.yaml\n')
    assert 'initial_model' not in learner(world='ranges', params=params)


def test_diffdrive_initial_model_is_one_all_space_region_per_action() -> None:
    model = load_initial_model(CONFIG / 'initial_model_diffdrive.yaml')
    assert model.actions == ('forward', 'backward', 'turn_left', 'turn_right')
    assert [model.nominal(a) for a in model.actions] == [
        (1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -1)]
    regions = model.regions()
    assert all(len(r) == 1 and r[0].box == Box.everything(3) for r in regions.values())


def test_diffdrive_initial_model_is_right_facing_plus_x_and_wrong_facing_elsewhere() -> None:
    """As inadequate as the default world's: the simulator disagrees with it away from 0."""
    model = load_initial_model(CONFIG / 'initial_model_diffdrive.yaml')
    sim = Simulator(load_world('diffdrive'))

    def behaviour(action: str, heading: float) -> tuple[int, ...]:
        before = sim.reset([5.0, 2.0, heading])
        change = sim.step(action) - before
        return tuple(int(v) for v in (change > 1e-12).astype(int) - (change < -1e-12))

    assert behaviour('forward', 0.0) == model.nominal('forward')
    assert behaviour('forward', math.pi / 4) == (1, 1, 0) != model.nominal('forward')
    assert behaviour('forward', -math.pi) == (-1, 0, 0)
    assert behaviour('turn_left', 0.0) == model.nominal('turn_left')
    assert behaviour('turn_left', 7 * math.pi / 8) == (0, 0, -1)  # the wrap
    assert behaviour('turn_right', -math.pi) == (0, 0, 1)
