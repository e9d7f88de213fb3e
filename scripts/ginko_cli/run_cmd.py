"""`scripts/ginko run`: the main job. Start the graph, wander as in the paper's experiment while
the learner learns, then navigate to goal regions through /ginko/navigate, then summarise."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

from ginko_cli import CommandError
from ginko_cli.graph import DEFAULT_GOAL, HOME_GOAL, add_graph_arguments, format_box, make_session

# Navigation tasks in the default world: the far corner needs going around both obstacles.
TASKS = [DEFAULT_GOAL, HOME_GOAL, DEFAULT_GOAL, ([4.5, 0.5], [5.5, 1.5]), ([1.0, 8.0],
                                                                          [2.0, 9.0]), HOME_GOAL]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_graph_arguments(parser)
    parser.add_argument('--steps', type=int, default=20000,
                        help='random-wander steps (the paper ran more than 20,000)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the wander')
    parser.add_argument('--seeds', type=int, default=1,
                        help='run this many seeds (seed, seed+1, ...) in sub-folders seed<k> '
                             'and report them pooled')
    parser.add_argument('--no-report', action='store_true',
                        help='skip report.md and the figures at the end')
    parser.add_argument('--max-hold', type=int, default=10,
                        help='most steps a random action is held')
    parser.add_argument('--no-tasks', action='store_true',
                        help='skip the navigation tasks after the wander')


def say(line: str) -> None:
    print(line, flush=True)


def wander(session, commander, steps: int, seed: int, max_hold: int) -> float:
    """Run explorer_node for ``steps`` lock-step steps; show progress; return steps/s."""
    from tqdm import tqdm
    log = open(session.out / 'logs' / 'ginko_explorer.log', 'a')
    start_status = commander.learner_status(timeout=5.0)
    base = start_status.experiences if start_status else 0
    proc = subprocess.Popen(
        [sys.executable, '-m', 'ginko_monitor.explorer_node', '--ros-args',
         '-p', f'steps:={steps}', '-p', f'seed:={seed}', '-p', f'max_hold:={max_hold}'],
        env=session.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        preexec_fn=session.preexec_fn('ginko_explorer'))
    start = time.monotonic()
    tty = sys.stdout.isatty()
    with tqdm(total=steps, desc='wander', unit='step', file=sys.stdout, disable=not tty) as bar:
        tenth = 0
        learned = 0
        while True:
            commander.spin(0.2)
            status = commander.learner_status()
            if status is not None:
                now = min(status.experiences - base, steps)
                bar.update(now - learned)
                learned = now
                if not tty and learned * 10 // max(steps, 1) > tenth:
                    tenth = learned * 10 // max(steps, 1)
                    say(f'  wander: {learned} of {steps} steps learned')
            for line in session.supervise():
                say(line)
            if proc.poll() is not None and learned >= steps:
                break
            if proc.poll() not in (None, 0):
                raise CommandError(f'the explorer failed (exit {proc.returncode}); see '
                                   f'{session.out / "logs" / "ginko_explorer.log"}')
            if proc.poll() == 0 and time.monotonic() - start > 600:
                raise CommandError('the learner did not acknowledge every step in time')
    log.close()
    return steps / max(time.monotonic() - start, 1e-9)


def run(args: argparse.Namespace) -> int:
    from ginko_cli.graph import run_folder
    if args.steps < 0:
        raise CommandError(f'--steps must be >= 0, got {args.steps}')
    if args.seeds < 1:
        raise CommandError(f'--seeds must be >= 1, got {args.seeds}')
    out = run_folder(args.out)
    runs = [out] if args.seeds == 1 else [out / f'seed{args.seed + k}' for k in range(args.seeds)]
    failed = 0
    for k, run_dir in enumerate(runs):
        failed += run_one(args, run_dir, args.seed + k)
    if not args.no_report and args.steps:
        from ginko_cli.report_cmd import write_report
        try:
            report = write_report(runs, out, say=say)
            say(f'report: {report}')
        except CommandError as err:
            say(f'no report: {err}')
    return 1 if failed else 0


def run_one(args: argparse.Namespace, out, seed: int) -> int:
    """One seed: up, wander, navigate, summary.json; return 1 when a task failed."""
    from ginko_commander import CommanderError, GinkoCommander
    from ginko_commander.session import SessionError
    args.out = out
    session = make_session(args)
    say(f'starting GINKO in {session.out} ...')
    try:
        session.start()
    except SessionError as err:
        raise CommandError(str(err)) from err
    summary: dict = {'out': str(session.out), 'domain': session.domain, 'steps': args.steps,
                     'seed': seed, 'tasks': []}
    try:
        say(f'GINKO is up on ROS_DOMAIN_ID={session.domain}')
        if session.cpus_line():
            say('  ' + session.cpus_line())
        with GinkoCommander(domain_id=session.domain) as commander:
            if args.steps:
                say(f'wandering {args.steps} steps (seed {seed}) while learning ...')
                summary['wander_steps_per_s'] = round(
                    wander(session, commander, args.steps, seed, args.max_hold), 1)
            model = commander.get_model().model
            summary['after_wander'] = _model_summary(model)
            say(_model_line('after the wander', model))
            if not args.no_tasks:
                commander.reset()
                for lower, upper in TASKS:
                    summary['tasks'].append(_navigate(commander, lower, upper))
                model = commander.get_model().model
                summary['final'] = _model_summary(model)
                say(_model_line('after the tasks', model))
    except CommanderError as err:
        raise CommandError(str(err)) from err
    finally:
        session.stop()
    ok = sum(t['success'] for t in summary['tasks'])
    if summary['tasks']:
        say(f'navigation: {ok} of {len(summary["tasks"])} tasks reached their goal')
    (session.out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    say(f'wrote {session.out / "summary.json"}; logs in {session.out / "logs"}'
        + (f'; bag in {session.out / "bag"}' if session.record else ''))
    return 0 if ok == len(summary['tasks']) else 1


def _navigate(commander, lower, upper) -> dict:
    start = time.monotonic()
    commander.navigate(lower, upper)
    result = commander.wait_for_task(timeout=900)
    task = {'goal_lower': lower, 'goal_upper': upper, 'success': result.success,
            'message': result.message, 'steps_taken': result.steps_taken,
            'patch_plans': result.patch_plans, 'replans': result.replans,
            'explore_steps': result.explore_steps,
            'seconds': round(time.monotonic() - start, 2)}
    say(f'  navigate to {format_box(lower, upper)}: '
        f'{"reached" if result.success else "FAILED"} in {result.steps_taken} steps '
        f'({result.patch_plans} patch plans, {result.replans} replans) - {result.message}')
    return task


def _model_summary(model) -> dict:
    per_action: dict[str, int] = {}
    for region in model.regions:
        per_action[region.action] = per_action.get(region.action, 0) + 1
    return {'experiences': model.experiences, 'misclassifications': model.misclassifications,
            'repartitions': model.repartitions, 'regions': per_action}


def _model_line(when: str, model) -> str:
    s = _model_summary(model)
    regions = ', '.join(f'{a} {n}' for a, n in s['regions'].items())
    return (f'model {when}: {s["experiences"]} experiences, {s["misclassifications"]} '
            f'misclassifications, {s["repartitions"]} repartitions; regions: {regions}')
