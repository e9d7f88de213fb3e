"""`scripts/ginko plan`: a /ginko/plan client for users without a ROS install."""
from __future__ import annotations

import argparse
import json

from ginko_cli import CommandError
from ginko_cli.graph import (accept_infinite_bounds, add_namespace_argument, find_domain,
                             namespace_of, parse_goal)
from ginko_learner.box import format_box


def add_arguments(parser: argparse.ArgumentParser) -> None:
    accept_infinite_bounds(parser)
    parser.add_argument('--goal', type=float, nargs='+', required=True,
                        metavar='BOUND',
                        help='goal: one lower bound per sensor, then one upper bound '
                        'each (inf, -inf accepted): 8 8 9.5 9.5; with x, y, heading: '
                        '8 8 -inf 9.5 9.5 inf')
    parser.add_argument('--start', type=float, nargs='*', default=[],
                        help='start configuration (default: the robot\'s current one)')
    parser.add_argument('--cost', default='', choices=['', 'steps', 'expected_steps'])
    parser.add_argument('--max-depth', type=int, default=0)
    parser.add_argument('--domain', type=int, default=None)
    add_namespace_argument(parser)
    parser.add_argument('--json', action='store_true', help='print the response as JSON')
    parser.add_argument('--timeout', type=float, default=10.0)


def run(args: argparse.Namespace) -> int:
    from ginko_commander import CommanderError, GinkoCommander
    lower, upper = parse_goal(args.goal)
    namespace = namespace_of(args)
    domain = find_domain(args.domain, namespace)
    with GinkoCommander(domain_id=domain, timeout=args.timeout, namespace=namespace) as commander:
        try:
            response = commander.plan(lower, upper, args.start, max_depth=args.max_depth,
                                      cost=args.cost)
        except CommanderError as err:
            raise CommandError(
                f'{err} (domain {domain}; is `scripts/ginko up` running?)') from err
    if args.json:
        print(json.dumps({
            'success': response.success, 'message': response.message,
            'start': list(response.start), 'planning_time_ms': response.planning_time_ms,
            'steps': [{'action': s.action, 'oqb_lower': list(s.oqb.lower),
                       'oqb_upper': list(s.oqb.upper),
                       'expected_behaviour': list(s.expected_behaviour),
                       'expected_steps': s.expected_steps} for s in response.steps]}))
        return 0 if response.success else 1
    if not response.success:
        print(f'no plan: {response.message}')
        return 1
    print(f'plan from {list(response.start)} to {format_box(lower, upper)}: '
          f'{len(response.steps)} steps ({response.planning_time_ms:.2f} ms)')
    for i, step in enumerate(response.steps):
        oqb = format_box(step.oqb.lower, step.oqb.upper)
        print(f'  {i + 1:>2}. {step.action:<12} in OQB {oqb}'
              f'  until {format_box(step.next_region.lower, step.next_region.upper)}')
    return 0
