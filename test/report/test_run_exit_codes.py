"""`scripts/ginko run` writes the report whether or not every task reached its goal, and its exit
code says which: 0 all reached, 1 some not, 2 bad input (issue 19, item 6). The graph is left
out: each seed's run is replaced by its outcome."""
from __future__ import annotations

import argparse
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def cli(monkeypatch, tmp_path):
    """run_cmd with each seed's graph run replaced: seeds in ``failing`` miss a task."""
    monkeypatch.syspath_prepend(str(REPO / 'scripts'))
    from ginko_cli import graph, report_cmd, run_cmd
    state = {'failing': set(), 'reports': []}

    def run_one(args, out, seed):
        return 1 if seed in state['failing'] else 0

    def run_seeds(args, out):  # the sweep of seeds (ginko_lab.sweep), each seed's outcome
        seeds = range(args.seed, args.seed + args.seeds)
        return ([out / f'seed{s}' for s in seeds],
                sum(1 for s in seeds if s in state['failing']))

    def write_report(runs, out, **kwargs):
        state['reports'].append((list(runs), out))
        return out / 'report.md'

    monkeypatch.setattr(run_cmd, 'run_one', run_one)
    monkeypatch.setattr(run_cmd, 'run_seeds', run_seeds)
    monkeypatch.setattr(report_cmd, 'write_report', write_report)
    monkeypatch.setattr(graph, 'run_folder', lambda out: tmp_path)

    def run(*argv: str) -> int:
        parser = argparse.ArgumentParser()
        run_cmd.add_arguments(parser)
        return run_cmd.run(parser.parse_args(list(argv)))

    state['run'] = run
    state['CommandError'] = __import__('ginko_cli').CommandError
    return state


def test_run_with_every_task_reached_writes_the_report_and_exits_0(cli, tmp_path):
    assert cli['run']('--seeds', '2', '--steps', '10') == 0
    assert cli['reports'] == [([tmp_path / 'seed0', tmp_path / 'seed1'], tmp_path)]


def test_run_with_a_task_missed_still_writes_the_report_and_exits_1(cli, tmp_path):
    cli['failing'].add(1)
    assert cli['run']('--seeds', '2', '--steps', '10') == 1
    assert cli['reports'] == [([tmp_path / 'seed0', tmp_path / 'seed1'], tmp_path)]


def test_run_with_bad_input_is_a_command_error_exit_2(cli):
    with pytest.raises(cli['CommandError'], match='--seeds must be >= 1, got 0'):
        cli['run']('--seeds', '0')
    with pytest.raises(cli['CommandError'], match='--steps must be >= 0, got -5'):
        cli['run']('--steps', '-5')
    assert cli['reports'] == []
