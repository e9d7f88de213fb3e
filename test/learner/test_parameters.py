"""The learner's defaults are written once: the params file, the node and the memory agree."""
from __future__ import annotations

import inspect
import json
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from ginko_learner.errors import InvalidParameterError
from ginko_learner.memory import RegionMemory
from ginko_learner.parameters import DEFAULTS, LearnerParameters, NodeSettings

REPO = Path(__file__).resolve().parents[2]


def test_the_shipped_params_file_holds_the_learner_defaults():
    data = yaml.safe_load((REPO / 'ginko_commander' / 'params' / 'default.yaml').read_text())
    section = data['ginko_learner']['ros__parameters']
    defaults = {f.name: f.default for table in (LearnerParameters, NodeSettings)
                for f in fields(table)}
    assert set(section) <= set(defaults)
    # every strategy knob is in the file (the initial model's default is the shipped file)
    assert {f.name for f in fields(LearnerParameters)} - set(section) == {'initial_model'}
    assert section == {k: defaults[k] for k in section}


def test_region_memory_takes_its_keyword_defaults_from_the_parameters():
    signature = inspect.signature(RegionMemory.__init__).parameters
    for name in ('repartitioning', 'consistency', 'boundary', 'passive_interval', 'dead_band'):
        assert signature[name].default == getattr(DEFAULTS, name), name


def test_from_mapping_names_an_unknown_key_and_its_value():
    with pytest.raises(InvalidParameterError, match=r"'repartition' \(= 'complete'\)"):
        LearnerParameters.from_mapping({'repartition': 'complete'})
    # the node's own settings, recorded sensor names and use_sim_time decide nothing here
    assert LearnerParameters.from_mapping({'publish_period': 0.5, 'sensor_names': ['x'],
                                           'use_sim_time': True}) == DEFAULTS


@pytest.mark.parametrize('key, value, needle', [
    ('boundary', 'bold', "boundary must be one of .*'bold'"),
    ('consistency', '', "consistency must be one of .*''"),
    ('passive_interval', 0, 'passive_interval must be an integer >= 1; got 0'),
    ('passive_interval', True, 'passive_interval .* got True'),
    ('dead_band', 'wide', "dead_band .* got 'wide'"),
    ('dead_band', [0.1, float('nan')], r'dead_band .* got \[0.1, nan\]'),
    ('initial_model', 3, 'initial_model must be a path or a model; got 3'),
    ('significance', 'holm', "significance must be one of .*'holm'"),
    ('split_ranking', 'gini', "split_ranking must be one of .*'gini'"),
    ('t_alpha', -1.0, r't_alpha must be a number in \[0, 100\]; got -1.0')])
def test_a_bad_value_is_refused_naming_the_parameter_and_the_value(key, value, needle):
    with pytest.raises(InvalidParameterError, match=needle):
        LearnerParameters.from_mapping({key: value})


def test_values_are_normalised_as_a_params_file_and_a_recording_give_them():
    p = LearnerParameters.from_mapping({'passive_interval': 40.0, 'dead_band': [1e-6, '0.1']})
    assert p.passive_interval == 40 and p.dead_band == (1e-6, 0.1)
    assert p.strategy() == {'repartitioning': 'incremental', 'consistency': 'active',
                            'boundary': 'conservative', 'passive_interval': 40,
                            'dead_band': [1e-6, 0.1], 'significance': 'bonferroni',
                            't_alpha': 1.0, 'split_ranking': 'null_error'}


def test_the_paper_profile_gives_the_memory_a_fixed_t_alpha_and_the_papers_ranking():
    data = yaml.safe_load((REPO / 'ginko_commander' / 'params' / 'paper.yaml').read_text())
    paper = LearnerParameters.from_mapping(data['ginko_learner']['ros__parameters'])
    assert paper.memory_options() == {'t_alpha': 1.0, 'split_ranking': 'dissimilarity'}
    assert DEFAULTS.memory_options() == {'t_alpha': None, 'split_ranking': 'null_error'}
    from ginko_learner.initial_model import initial_model_from_dict
    from ginko_learner.replay import memory_from_parameters
    model = initial_model_from_dict({'sensors': ['x'], 'actions': {'right': {'x': 1}}})
    memory = memory_from_parameters(paper, model)
    assert (memory._t_alpha, memory._split_ranking) == (1.0, 'dissimilarity')


@pytest.mark.ros
def test_the_learner_node_declares_every_parameter_with_its_default_and_description(ros_env):
    code = """
import json, rclpy
from ginko_learner.learner_node import LearnerNode
rclpy.init()
node = LearnerNode()
out = {}
for name, p in node._parameters.items():
    d = node.describe_parameter(name)
    out[name] = [p.value, d.description, [[r.from_value, r.to_value] for r in
                 list(d.integer_range) + list(d.floating_point_range)]]
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
"""
    done = subprocess.run([sys.executable, '-c', code], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    declared = json.loads(done.stdout.strip().splitlines()[-1])
    from ginko_learner.initial_model import default_initial_model_path
    for table in (LearnerParameters, NodeSettings):
        for f in fields(table):
            value, description, ranges = declared[f.name]
            default = str(default_initial_model_path()) if f.name == 'initial_model' \
                else list(f.default) if isinstance(f.default, tuple) else f.default
            assert value == default, f.name
            assert description == f.metadata['description'], f.name
            expected = f.metadata['integer_range'] or f.metadata['floating_point_range']
            assert ranges == ([list(expected)] if expected else []), f.name
