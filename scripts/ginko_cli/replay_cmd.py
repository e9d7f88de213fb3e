"""`scripts/ginko replay BAG`: a bag's configurations and actions back onto a running graph.

Like `ros2 bag play`: the recorded CDR bytes are published unchanged with the recorded QoS, in
recorded (log-time) order, at recorded speed times `--rate`, so a running learner learns the
same stream again; unlike it, it never outruns the learner (``ginko_commander.player``, paced
by the experiences each prefix of the stream forms: ``ginko_lab.experiences``).
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from ginko_cli import CommandError

DEFAULT_TOPICS = ('/ginko/configuration', '/ginko/executed_action')
MAX_DEPTH = 1_000_000
"""Publisher history cap: reliable delivery retransmits only what the history still holds, and
DDS acknowledgements lag by a heartbeat (3 s), so the history keeps every message replayed."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, metavar='BAG',
                        help='a bag folder, an .mcap file, or a run folder holding bag/')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID of the graph (default: ROS_DOMAIN_ID or the newest '
                        'run\'s)')
    from ginko_cli.graph import add_namespace_argument
    add_namespace_argument(parser)
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument('--rate', type=float, default=1.0, metavar='R',
                      help='speed factor over the recorded timing (default 1: recorded speed)')
    pace.add_argument('--fast', action='store_true',
                      help='as fast as the learner acknowledges, without the recorded timing')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS), metavar='TOPIC',
                        help='topics to publish (default: %(default)s)')
    parser.add_argument('--salvage', action='store_true',
                        help='replay the readable part of a truncated bag')
    parser.add_argument('--wait', type=float, default=30.0, metavar='S',
                        help='seconds to wait for subscribers and acknowledgements')


def run(args: argparse.Namespace) -> int:
    from ginko_bag.errors import BagError
    from ginko_cli.graph import find_domain, namespace_of
    from ginko_commander.errors import CommanderError
    from ginko_commander.player import BagPlayer
    from ginko_lab.errors import LabError
    from ginko_lab.bag_columns import read_for_replay
    from ginko_lab.experiences import formed_counts
    from ginko_lab.runs import resolve_bag
    from ginko_ros.errors import CdrError

    if not args.fast and not (args.rate > 0 and args.rate < float('inf')):
        raise CommandError(f'--rate must be a positive number, got {args.rate}')
    topics = [t if t.startswith('/') else f'/{t}' for t in args.topics]
    try:
        bag, _ = resolve_bag(args.bag)
        messages, types, qos = read_for_replay(bag, topics, salvage=args.salvage)
    except (BagError, LabError) as err:
        raise CommandError(str(err)) from err
    if not messages:
        raise CommandError(f'{bag} holds no messages of {", ".join(topics)}')
    namespace = namespace_of(args)
    domain = find_domain(args.domain, namespace)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        player = BagPlayer(domain, types, qos, wait=args.wait,
                           depth=max(1, min(len(messages), MAX_DEPTH)), formed=formed_counts,
                           namespace=namespace)
        try:
            stats = player.play(messages, rate=None if args.fast else args.rate)
        finally:
            player.close()
    except CommanderError as err:
        raise CommandError(str(err)) from err
    except CdrError as err:
        raise CommandError(f'{bag}: {err}') from err
    counts = ', '.join(f'{t}: {n}' for t, n in stats['published'].items())
    line = (f'replayed {stats["messages"]} messages ({counts}) of {bag} onto domain {domain} in '
            f'{stats["seconds"]:.2f} s ({stats["messages"] / max(stats["seconds"], 1e-9):,.0f} '
            'messages/s)')
    if stats['expected'] is not None:
        line += (f'; the learner acknowledged {stats["acknowledged"]} of the '
                 f'{stats["expected"]} experiences the stream forms')
    print(line)
    if stats['expected'] is not None and stats['acknowledged'] < stats['expected']:
        raise CommandError(f'the learner acknowledged only {stats["acknowledged"]} of '
                           f'{stats["expected"]} experiences within {args.wait:.0f} s')
    return 0

