"""`scripts/ginko navigate`: send a /ginko/navigate goal and follow its feedback."""
from __future__ import annotations

import argparse

from ginko_cli import CommandError
from ginko_cli.graph import (accept_infinite_bounds, add_namespace_argument, find_domain,
                             namespace_of, parse_goal)
from ginko_learner.box import format_box


def add_arguments(parser: argparse.ArgumentParser) -> None:
    accept_infinite_bounds(parser)
    parser.add_argument('--goal', type=float, nargs='+', required=True, metavar='BOUND',
                        help='goal: one lower bound per sensor, then one upper bound '
                        'each (inf, -inf accepted): 8 8 9.5 9.5; with x, y, heading: '
                        '8 8 -inf 9.5 9.5 inf')
    parser.add_argument('--max-steps', type=int, default=0)
    parser.add_argument('--max-replans', type=int, default=0)
    parser.add_argument('--max-explore-steps', type=int, default=0)
    parser.add_argument('--ask-for-assistance', action='store_true')
    parser.add_argument('--domain', type=int, default=None)
    add_namespace_argument(parser)
    parser.add_argument('--timeout', type=float, default=600.0,
                        help='seconds to wait for the navigation to end')


def run(args: argparse.Namespace) -> int:
    from ginko_commander import CommanderError, GinkoCommander
    lower, upper = parse_goal(args.goal)
    namespace = namespace_of(args)
    domain = find_domain(args.domain, namespace)
    with GinkoCommander(domain_id=domain, timeout=10.0, namespace=namespace) as commander:
        try:
            accepted = commander.navigate(
                lower, upper, max_steps=args.max_steps, max_replans=args.max_replans,
                max_explore_steps=args.max_explore_steps,
                ask_for_assistance=args.ask_for_assistance)
        except CommanderError as err:
            raise CommandError(
                f'{err} (domain {domain}; is `scripts/ginko up` running?)') from err
        if not accepted:
            print('goal rejected')
            return 1
        print(f'navigating to {format_box(lower, upper)} ...')
        last = None
        try:
            while not commander.is_task_complete(0.2):
                fb = commander.get_feedback()
                if fb is not None and (fb.phase, fb.plan_index, fb.action) != last:
                    last = (fb.phase, fb.plan_index, fb.action)
                    print(f'  [{fb.phase}] step {fb.steps_taken}: {fb.action or "-"} '
                          f'(plan step {fb.plan_index + 1}/{fb.plan_length}) at '
                          f'{[round(v, 3) for v in fb.configuration]}')
        except KeyboardInterrupt:
            commander.cancel_task()
            commander.wait_for_task(30.0)
        result = commander.get_result()
    if result is None:
        raise CommandError(f'no result from the navigation (domain {domain})')
    print(f'{"reached" if result.success else "failed"}: {result.message} '
          f'({result.steps_taken} steps, {result.patch_plans} patch plans, {result.replans} '
          f'replans, {result.explore_steps} exploration steps)')
    return 0 if result.success else 1
