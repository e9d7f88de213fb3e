"""`scripts/ginko report` on small runs made without ROS: files, keys and figures."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

KEYS = ('seeds', 'misclassification_first_1000', 'misclassification_last_5000', 'decay_rate',
        'decay_rate_ci95', 'decay_p_value', 'regions_final', 'nav_success_learned',
        'nav_success_initial')
NEW_KEYS = ('profile', 'nav_success_initial_navigator', 'nav_steps_learned', 'nav_steps_initial',
            'plan_success_learned_fixed', 'plan_success_initial_fixed', 'decay_dispersion',
            'decay_p_value_quasi', 'decay_p_value_seeds', 'decay_shape_p_value',
            'decay_best_shape')
FIGURES = ('partitions_move_right.png', 'partitions_final.png', 'misclassification.png',
           'repartition.png', 'regions.png', 'planning.png')


STEPS = 20000


def _deterministic_runs(intensity, seeds: int = 5) -> list[np.ndarray]:
    """Event flags whose counts follow ``intensity`` (the cumulative rate) to within one event:
    an event wherever the cumulative intensity, shifted by k / seeds for seed k, passes an
    integer."""
    t = np.arange(STEPS + 1)
    out = []
    for k in range(seeds):
        level = np.floor(intensity(t) + k / seeds)
        out.append(np.diff(level) > 0)
    return out


def _keys(runs):
    from ginko_lab.analysis import analyse_rate
    from ginko_lab.report import _judge, misclassification_keys
    return misclassification_keys(analyse_rate(runs), _judge(runs))


def test_report_keys_recover_a_known_exponential_decay():
    a, b = 0.05, 3e-4
    data = _keys(_deterministic_runs(lambda t: a / b * -np.expm1(-b * t)))
    assert data['decay_rate'] == pytest.approx(b, rel=0.03)
    lo, hi = data['decay_rate_ci95']
    assert lo < b < hi and hi - lo < 0.3 * b
    assert data['misclassification_first_1000'] == pytest.approx(
        a * -math.expm1(-b * 1000) / (b * 1000), abs=1 / 1000)
    assert data['decay_p_value'] < 1e-100
    assert data['decay_p_value_quasi'] < 1e-6  # F(1, 7): seven windows' worth of dispersion
    assert data['decay_p_value_seeds'] < 1e-6
    assert data['decay_dispersion'] < 1  # counts within one event of their expectation
    assert data['decay_shape_p_value'] > 0.05
    assert data['decay_best_shape'] == 'exponential'


def test_report_keys_of_a_constant_rate_find_no_decay():
    data = _keys(_deterministic_runs(lambda t: t / 25.0))  # one event every 25 steps
    assert data['misclassification_first_1000'] == 0.04
    assert data['misclassification_last_5000'] == 0.04
    assert data['misclassification_fall'] == 1.0
    assert data['decay_rate'] == pytest.approx(0.0, abs=1e-7)
    assert data['decay_p_value'] == pytest.approx(1.0, abs=1e-5)  # b found to 1e-11
    assert data['decay_p_value_quasi'] == pytest.approx(1.0, abs=1e-5)
    assert data['decay_p_value_seeds'] == 1.0  # every seed's rate is 0 (to 1e-11 per step)
    assert data['decay_best_shape'] == 'constant'


def test_report_keys_are_null_when_there_is_nothing_to_judge():
    runs = [np.zeros(150, dtype=bool) for _ in range(2)]
    runs[0][[3, 30, 60, 120]] = True  # four windows: too few for the two-phase shape
    data = _keys(runs)
    assert data['decay_rate'] is not None
    for key in ('decay_dispersion', 'decay_p_value_quasi', 'decay_p_value_seeds',
                'decay_shape_p_value', 'decay_best_shape'):
        assert data[key] is None, key


def live_tasks(n_ok: int, n_failed: int) -> list[dict]:
    """summary.json tasks as `scripts/ginko run` writes them."""
    task = {'goal_lower': [8.0, 8.0], 'goal_upper': [9.5, 9.5], 'message': 'x',
            'steps_taken': 120, 'patch_plans': 1, 'replans': 0, 'explore_steps': 0}
    return [{**task, 'success': True}] * n_ok + [{**task, 'success': False}] * n_failed


def add_live_tasks(run: Path, tasks: list[dict]) -> None:
    path = run / 'summary.json'
    summary = json.loads(path.read_text())
    summary['tasks'] = tasks
    path.write_text(json.dumps(summary))


def assert_png_is_a_picture(path: Path) -> None:
    import matplotlib.image as mpimg
    assert path.stat().st_size > 20_000, f'{path.name} is suspiciously small'
    image = mpimg.imread(path)
    assert image.shape[0] >= 300 and image.shape[1] >= 400
    rgb = image[..., :3]
    assert rgb.std() > 0.05, f'{path.name} is nearly uniform'
    # more than a few colours: regions, obstacles, lines and text were drawn
    assert len(np.unique((rgb[::4, ::4] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 20


def _learned_directly(run: Path):
    """The run's misclassifications and the memory, learning its journal in a fresh memory."""
    from ginko_learner.initial_model import load_initial_model
    from ginko_learner.journal import read_journal
    from ginko_learner.memory import RegionMemory
    repo = Path(__file__).resolve().parents[2]
    model = load_initial_model(repo / 'ginko_learner' / 'config' / 'initial_model.yaml')
    memory = RegionMemory(model.sensors, model)
    flags = [memory.observe(e.before, e.action, e.after).misclassified
             for e in read_journal(run / 'memory' / 'experiences.jsonl')]
    return flags, memory


@pytest.mark.slow
def test_report_of_one_offline_run_writes_markdown_json_and_legible_figures(
        make_run, ginko, load_json, tmp_path):
    from ginko_lab.decay import judge_decay
    run = make_run('seed0', seed=0, steps=2000)
    add_live_tasks(run, live_tasks(5, 1))
    result = ginko('report', str(run))
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(run / 'report.json')
    for key in KEYS + NEW_KEYS:
        assert key in data, key
    assert data['profile'] == 'default'
    assert data['seeds'] == [0]
    assert data['steps_analysed'] == 2000
    assert (data['first_window_steps'], data['last_window_steps']) == (500, 500)
    flags, _ = _learned_directly(run)
    assert data['misclassification_first_1000'] == pytest.approx(np.mean(flags[:500]))
    assert data['misclassification_last_5000'] == pytest.approx(np.mean(flags[1500:2000]))
    assert data['misclassification_last_5000'] < data['misclassification_first_1000']
    windows = data['misclassification']['windows']
    assert windows[0] == {'start': 0, 'end': 25, 'events': sum(flags[:25]), 'steps': 25,
                          'rate': sum(flags[:25]) / 25}
    assert [w['events'] for w in windows[1:3]] == [sum(flags[25:50]), sum(flags[50:100])]
    assert sum(w['events'] for w in windows) == data['misclassification']['events'] == \
        sum(flags)
    verdict = judge_decay([flags])
    assert data['decay_p_value_quasi'] == pytest.approx(verdict.p_value_quasi)
    assert data['decay_dispersion'] == pytest.approx(verdict.dispersion)
    assert data['decay_shape_p_value'] == pytest.approx(verdict.shape_p_value)
    assert data['decay_best_shape'] == verdict.best_shape
    assert data['decay_p_value_seeds'] is None  # one seed: no seed-level test
    assert data['regions_final'] > data['regions_initial'] == 4
    assert data['nav_success_learned'] == pytest.approx(5 / 6)  # the live tasks
    assert data['nav_success_learned_live'] == pytest.approx(5 / 6)
    # Both models under the same executor on the same 16 tasks (6 of the run, 10 detours).
    planning = data['planning']
    for key in ('initial_navigator', 'learned_navigator', 'initial_reactive',
                'learned_reactive'):
        assert planning[key]['tasks'] == 16, key
    assert data['nav_success_initial_navigator'] == \
        planning['initial_navigator']['succeeded'] / 16
    assert data['nav_success_learned_navigator'] == \
        planning['learned_navigator']['succeeded'] / 16
    assert data['nav_steps_initial'] == planning['initial_navigator']['mean_action_steps']
    assert data['nav_steps_learned'] == planning['learned_navigator']['mean_action_steps']
    assert data['plan_success_learned_fixed'] == data['nav_success_learned_offline'] == \
        planning['learned_reactive']['succeeded'] / 16
    assert data['plan_success_initial_fixed'] == data['nav_success_initial'] == \
        planning['initial_reactive']['succeeded'] / 16
    assert data['nav_success_initial'] < 0.5  # the fixed initial model fails most detours
    # the navigator learns its way from the bare initial model too (issue 16, item 1)
    assert data['nav_success_initial_navigator'] > data['nav_success_initial']
    acc = data['acceptance']
    assert acc['rate_falls']['target'] == 10.0
    assert acc['nav_learned_at_least_95'] == {
        'value': 5 / 6, 'target': 0.95, 'pass': False,
        'miss': '83.3 % reached, 11.7 points short of 95 %',
        'executor': acc['nav_learned_at_least_95']['executor']}
    assert 'live graph' in acc['nav_learned_at_least_95']['executor']
    assert acc['nav_fewer_steps_learned']['pass'] == (
        data['nav_steps_learned'] < data['nav_steps_initial'])
    md = (run / 'report.md').read_text()
    assert '## Acceptance' in md and 'Not the acceptance setting' in md
    assert 'FAIL: 83.3 % reached, 11.7 points short of 95 %' in md
    assert '**What the data show.** The misclassification rate' in md
    assert '| initial | navigation loop, learning on | 16 |' in md
    for name in FIGURES:
        assert f'({name})' in md
        assert_png_is_a_picture(run / name)


@pytest.mark.slow
def test_report_of_two_runs_pools_their_seeds_into_one_folder(make_run, ginko, load_json,
                                                               tmp_path):
    runs = [make_run(f'seed{s}', seed=s, steps=1500) for s in (3, 4)]
    out = tmp_path / 'pooled'
    result = ginko('report', *map(str, runs), '--out', str(out), '--no-plans')
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(out / 'report.json')
    assert data['seeds'] == [3, 4]
    assert data['misclassification']['windows'][-1]['steps'] == 2 * (1500 - 800)
    assert data['nav_success_learned'] is None and data['nav_success_initial'] is None
    per_run = data['misclassification']['per_run']
    pooled = data['misclassification_first_1000']
    assert pooled == pytest.approx(np.mean([r['first_rate'] for r in per_run]))
    assert not (out / 'planning.png').exists()
    for name in FIGURES[:5]:
        assert_png_is_a_picture(out / name)


def test_report_of_a_missing_run_is_a_one_line_error_with_exit_code_2(ginko, tmp_path):
    result = ginko('report', str(tmp_path / 'nothing'))
    assert result.returncode == 2
    assert 'no such run folder or bag' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_report_of_a_folder_without_experiences_is_a_clear_error(ginko, tmp_path):
    (tmp_path / 'empty').mkdir()
    result = ginko('report', str(tmp_path / 'empty'))
    assert result.returncode == 2
    assert 'no journal' in result.stderr


def test_replayed_journal_learns_the_same_counts_as_learning_it_directly(
        make_run, ginko, load_json, tmp_path):
    run = make_run('seed1', seed=1, steps=800)
    flags, memory = _learned_directly(run)
    result = ginko('report', str(run), '--no-plans')
    assert result.returncode == 0, result.stderr
    data = load_json(run / 'report.json')
    assert data['misclassification']['events'] == sum(flags)
    assert data['regions_final'] == memory.n_regions()
    assert data['parameters_source'] == ['session']
    assert math.isclose(data['misclassification_first_1000'], np.mean(flags[:200]))


def _bench(name: str):
    import importlib.util
    path = Path(__file__).resolve().parents[2] / 'bench' / f'{name}.py'
    spec = importlib.util.spec_from_file_location(f'ginko_bench_{name}', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_report_of_a_bag_pairs_its_messages_and_uses_its_latched_parameters(
        ginko, load_json, tmp_path):
    from ginko_learner.initial_model import initial_model_from_dict
    from ginko_learner.memory import RegionMemory
    relearn_bench = _bench('relearn_rate')  # a missing bag writer fails the test
    write_bag = relearn_bench.write_bag
    run = tmp_path / 'run'
    run.mkdir()
    _, experiences = write_bag(run / 'bag', 600, 5)
    params = relearn_bench.learner_parameters()
    model = initial_model_from_dict(params['initial_model'])
    memory = RegionMemory(model.sensors, model)
    flags = [memory.observe(b, a, q).misclassified for b, a, q in experiences]
    result = ginko('report', str(run / 'bag'), '--no-plans')
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(run / 'report.json')  # a bag named bag: its run folder gets the report
    assert data['source'] == ['bag'] and data['parameters_source'] == ['bag']
    assert data['experiences'] == [600]
    assert data['misclassification']['events'] == sum(flags)
    assert data['regions_final'] == memory.n_regions()
