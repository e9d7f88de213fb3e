"""`scripts/ginko run`: the main job. Start the graph, wander as in the paper's experiment while
the learner learns, then navigate to goal regions through /ginko/navigate, then summarise.

The graph is driven by ``ginko_commander.experiment.run_experiment`` (the ablation's cells run
the same driver); the report at the end is ``ginko_lab.report``'s, written whether or not every
task reached its goal. Exit code: 0 every task reached its goal, 1 some did not, 2 bad input
(a one-line error).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Sequence

from ginko_cli import CommandError
from ginko_cli.graph import (accept_infinite_bounds, add_graph_arguments, make_session,
                             parse_goal)
from ginko_cli.sweep_args import SweepBar, add_sweep_arguments, argv_of, make_sweep

WANDER_GRACE = 600.0  # s without a new acknowledgement, the explorer done, before giving up


def add_arguments(parser: argparse.ArgumentParser) -> None:
    accept_infinite_bounds(parser)
    add_graph_arguments(parser)
    parser.add_argument('--goal', type=float, nargs='+', action='append', default=None,
                        metavar='BOUND', help='a navigation task after the wander (repeatable): '
                        'one lower bound per sensor, then one upper bound each (inf, -inf '
                        'accepted); default: the default world\'s tasks, none on a robot')
    parser.add_argument('--steps', type=int, default=20000,
                        help='random-wander steps (the paper ran more than 20,000)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the wander')
    parser.add_argument('--seeds', type=int, default=1,
                        help='run this many seeds (seed, seed+1, ...) in sub-folders seed<k> '
                             'and report them pooled; each seed a task on Dask distributed '
                             '(--jobs, --scheduler)')
    add_sweep_arguments(parser, jobs=1, what='seeds')
    parser.add_argument('--no-report', action='store_true',
                        help='skip report.md and the figures at the end')
    parser.add_argument('--max-hold', type=int, default=10,
                        help='most steps a random action is held')
    parser.add_argument('--no-tasks', action='store_true',
                        help='skip the navigation tasks after the wander')


def say(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from ginko_cli.graph import run_folder
    if args.steps < 0:
        raise CommandError(f'--steps must be >= 0, got {args.steps}')
    if args.seeds < 1:
        raise CommandError(f'--seeds must be >= 1, got {args.seeds}')
    out = run_folder(args.out)
    if args.seeds == 1 and args.scheduler is None:
        runs = [out]
        failed = run_one(args, out, args.seed)
    else:
        runs, failed = run_seeds(args, out)
    if not runs and not args.no_report:
        say('no report: no run folder is on this machine')
    elif args.robot is not None and not args.no_report:
        say('no report: the report replays runs in a simulated world; a robot run has its '
            'journal, bag and summary.json')
    elif not args.no_report and args.steps:
        from ginko_cli.report_cmd import write_report
        try:
            report = write_report(runs, out, say=say)
            say(f'report: {report}')
        except CommandError as err:
            say(f'no report: {err}')
    return 1 if failed else 0


SWEEP_ONLY = {'out', 'seed', 'seeds', 'jobs', 'scheduler', 'keep_on_workers', 'no_report'}


def run_seeds(args: argparse.Namespace, out) -> tuple[list, int]:
    """--seeds N as a Dask sweep of `run` once per seed; (run folders here, runs failed)."""
    from pathlib import Path

    from ginko_lab.errors import LabError
    from ginko_lab.sweep import run_sweep
    from ginko_lab.sweep_worker import command_run
    sweep = make_sweep(args)
    if args.domain is not None and (sweep.scheduler or sweep.jobs > 1):
        raise CommandError('--domain with seeds in parallel: every graph needs its own domain; '
                           'leave --domain out (each run takes a free one on its machine)')
    if args.robot is not None and (sweep.scheduler or sweep.jobs > 1):
        raise CommandError('--robot: one robot runs one graph at a time (--jobs 1, no '
                           '--scheduler)')
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    argv = ['run', *argv_of(parser, args, SWEEP_ONLY), '--no-report']
    specs = [{'out': str(out / f'seed{args.seed + k}'), 'seed': args.seed + k,
              'argv': [*argv, '--seed', str(args.seed + k)]} for k in range(args.seeds)]
    say(f'{args.seeds} seeds on {sweep.where()} into {out}')
    bar = SweepBar()
    try:
        results = run_sweep(command_run, specs, sweep, root=out, progress=bar)
    except LabError as err:
        raise CommandError(str(err)) from err
    finally:
        bar.close()
    for r in results:
        if r.get('worker_out'):
            say(f'  seed {r["spec"]["seed"]}: on the worker at {r["worker_out"]}')
    failed = sum(1 for r in results if not r.get('ok') or r.get('exit_code') != 0)
    return [Path(r['spec']['out']) for r in results
            if r.get('ok') and not r.get('worker_out')], failed


class _Progress:
    """The wander's progress: a bar on a terminal, a line every tenth otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stdout.isatty()
        self.bar: Any = None  # a tqdm bar once the wander starts, False once closed
        self.learned = 0
        self.tenth = 0

    def __call__(self, learned: int, steps: int) -> None:
        if self.bar is False:
            return
        if self.bar is None:  # made when the wander starts, after the lines before it
            from tqdm import tqdm
            self.bar = tqdm(total=steps, desc='wander', unit='step', file=sys.stdout,
                            disable=not self.tty)
        self.bar.update(learned - self.learned)
        self.learned = learned
        if not self.tty and learned * 10 // max(steps, 1) > self.tenth:
            self.tenth = learned * 10 // max(steps, 1)
            say(f'  wander: {learned} of {steps} steps learned')
        if learned >= steps:
            self.close()

    def close(self) -> None:
        if self.bar is not None and self.bar is not False:
            self.bar.close()
            self.bar = False  # closed: no second bar


def run_one(args: argparse.Namespace, out, seed: int) -> int:
    """One seed: up, wander, navigate, summary.json; return 1 when a task failed."""
    from ginko_commander.errors import SessionError
    from ginko_commander.experiment import run_experiment
    from ginko_lab.tasks import DEFAULT_TASKS
    args.out = out
    tasks: Sequence[Any] = DEFAULT_TASKS if args.robot is None else []
    if args.goal:
        tasks = [parse_goal(goal) for goal in args.goal]
    session = make_session(args)
    say(f'starting GINKO in {session.out} ...')
    progress = _Progress()
    try:
        graph = run_experiment(session, steps=args.steps, seed=seed,
                               tasks=None if args.no_tasks else tasks,
                               max_hold=args.max_hold, grace=WANDER_GRACE, say=say,
                               progress=progress)
    except SessionError as err:
        raise CommandError(str(err)) from err
    finally:
        progress.close()
    if graph.error is not None:
        raise CommandError(graph.error)
    if graph.wander is not None and graph.wander.learned < args.steps:
        raise CommandError('the learner did not acknowledge every step in time')
    summary: dict = {'out': str(session.out), 'domain': graph.domain, 'steps': args.steps,
                     'seed': seed, 'tasks': graph.tasks}
    if graph.wander is not None:
        summary['wander_steps_per_s'] = round(graph.wander.steps_per_s, 1)
    summary['after_wander'] = graph.after_wander
    if graph.final is not None:
        summary['final'] = graph.final
    ok = sum(t['success'] for t in summary['tasks'])
    if summary['tasks']:
        say(f'navigation: {ok} of {len(summary["tasks"])} tasks reached their goal')
    (session.out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    say(f'wrote {session.out / "summary.json"}; logs in {session.out / "logs"}'
        + (f'; bag in {session.out / "bag"}' if session.record else ''))
    return 0 if ok == len(summary['tasks']) else 1
