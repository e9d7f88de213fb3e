"""`scripts/ginko up`: start the whole node graph, print how to use it, supervise until Ctrl-C."""
from __future__ import annotations

import argparse
from pathlib import Path

from ginko_cli.graph import add_graph_arguments, cli_lines, make_session


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_graph_arguments(parser)
    parser.add_argument('--resume', type=Path, default=None, metavar='RUN',
                        help='with --robot: start the learner from the journal of the earlier '
                             'run folder RUN (made with the same robot file; copied, RUN stays '
                             'as it was), so learning accumulates across runs')


def say(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from ginko_commander.session import run_until_signalled
    session = make_session(args, user_domain=True)
    if session.domain_source == 'ROS_DOMAIN_ID' and session.requested_domain is not None:
        say(f'using ROS_DOMAIN_ID={session.requested_domain} from your environment '
            f'(--domain N overrides it)')

    def on_ready(s) -> None:
        scope = 'all interfaces' if not s.localhost_only else 'localhost only'
        where = f' in namespace {s.namespace}' if s.namespace else ''
        say(f'GINKO is up on ROS_DOMAIN_ID={s.domain}{where} ({scope}); run folder {s.out}')
        say('  nodes: ' + ', '.join(f'{n.name} (pid {n.process.pid})' for n in s.nodes))
        if s.cpus_line():
            say('  ' + s.cpus_line())
        robot = s.robot_run.robot if s.robot_run is not None else None
        if robot is not None:
            say(f'  robot {robot.name!r} ({s.robot_run.source}): sensors '
                f'{list(robot.sensor_names)}, actions {list(robot.action_names)}'
                + (f'; resumed from {s.robot_run.resumed_from}' if s.robot_run.resumed_from
                   else ''))
        if s.foxglove is not None:
            host = 'localhost' if s.localhost_only else '<this machine>'
            say(f'  live view: Foxglove app, Open connection, Foxglove WebSocket, '
                f'ws://{host}:{s.foxglove}' + (' (port 0: see logs/ginko_foxglove.log)'
                                               if s.foxglove == 0 else ''))
        say(cli_lines(s.domain, robot, s.namespace))
        say('Ctrl-C (or SIGTERM) stops everything.')

    say(f'starting GINKO in {session.out} ...')
    return run_until_signalled(session, say, on_ready)

