"""`scripts/ginko up`: start the whole node graph, print how to use it, supervise until Ctrl-C."""
from __future__ import annotations

import argparse

from ginko_cli.graph import add_graph_arguments, cli_lines, make_session


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_graph_arguments(parser)


def say(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from ginko_commander.session import run_until_signalled
    session = make_session(args)

    def on_ready(s) -> None:
        scope = 'all interfaces' if not s.localhost_only else 'localhost only'
        say(f'GINKO is up on ROS_DOMAIN_ID={s.domain} ({scope}); run folder {s.out}')
        say('  nodes: ' + ', '.join(f'{n.name} (pid {n.process.pid})' for n in s.nodes))
        if s.cpus_line():
            say('  ' + s.cpus_line())
        say(cli_lines(s.domain))
        say('Ctrl-C (or SIGTERM) stops everything.')

    say(f'starting GINKO in {session.out} ...')
    return run_until_signalled(session, say, on_ready)

