"""What `up`, `run`, `plan` and `navigate` share: run folders, domains, printing."""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

from ginko_cli import CommandError
from ginko_cli.bootstrap import ROOT

DEFAULT_GOAL = ([8.0, 8.0], [9.5, 9.5])  # the paper's far corner in the default world
HOME_GOAL = ([0.5, 0.5], [1.5, 1.5])


def add_namespace_argument(parser) -> None:
    parser.add_argument('--namespace', default='', metavar='NAME',
                        help='the graph\'s ROS namespace: every GINKO name under /NAME/ '
                             '(/NAME/ginko/plan); graphs in different namespaces share a '
                             'domain without crosstalk. Default: none (/ginko/...)')


def namespace_of(args) -> str:
    """--namespace as ROS writes it ('' or '/NAME'); CommandError when it is no ROS name."""
    from ginko_commander.session import SessionError, check_namespace
    try:
        return check_namespace(getattr(args, 'namespace', ''))
    except SessionError as err:
        raise CommandError(str(err)) from None


def add_graph_arguments(parser) -> None:
    add_namespace_argument(parser)
    parser.add_argument('--out', type=Path, default=None,
                        help='run folder (logs, memory, bag); default runs/<date-time>')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID 0..232; default (up): an exported ROS_DOMAIN_ID, '
                             'else a free one from 42 up')
    parser.add_argument('--world', default=None,
                        help='world name (default, noisy, ranges, diffdrive) or path to a '
                        'world YAML')
    parser.add_argument('--robot', type=Path, default=None, metavar='FILE',
                        help='GINKO on a ROS robot: its robot file (ginko_adapter/README.md); '
                             'starts ginko_adapter instead of the simulator, never resets')
    add_profile_argument(parser, 'the params file of every node')
    parser.add_argument('--params', type=Path, default=None,
                        help='params YAML for every node (ROS 2 params-file format); instead '
                             'of --profile')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='override one parameter, e.g. ginko_learner.boundary=liberal')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--all-interfaces', action='store_true',
                        help='discover beyond localhost, and serve --foxglove on every '
                             'interface (default: localhost only)')
    parser.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None,
                        metavar='PORT',
                        help='a live view: serve the graph\'s topics over the Foxglove '
                             'WebSocket protocol on PORT (default 8765) for the Foxglove app')
    parser.add_argument('--cpu-affinity', choices=('auto', 'lockstep', 'off'), default='auto',
                        help='lockstep: the simulator and the explorer on one core, the other '
                             'nodes on the rest (faster lock-step on few cores); auto: lockstep '
                             'on machines with 2-3 cores; off: the OS decides (use it for '
                             'several graphs at once). Default: auto')


def add_profile_argument(parser, what: str) -> None:
    """``--profile NAME``: a shipped profile (ginko_lab.profiles; docs/paper-profile.md)."""
    parser.add_argument('--profile', choices=('default', 'paper'), default=None,
                        help=f'a shipped profile as {what}: default (GINKO with our additions) '
                             'or paper (the paper\'s system as written; docs/paper-profile.md)')


def profile_params(args) -> Path | None:
    """The params file ``--profile``/``--params`` name (None: the default profile's)."""
    if args.profile is None:
        return args.params
    if args.params is not None:
        raise CommandError('give --profile or --params, not both')
    from ginko_lab.errors import LabError
    from ginko_lab.profiles import profile_file
    try:
        return profile_file(args.profile)
    except LabError as err:
        raise CommandError(str(err)) from err


def run_folder(out: Path | None) -> Path:
    if out is None:
        out = ROOT / 'runs' / time.strftime('%Y%m%d-%H%M%S')
    out = out.resolve()
    if out.exists() and not out.is_dir():
        raise CommandError(f'--out {out} exists and is not a folder')
    return out


def parse_overrides(items: list[str]) -> dict[str, dict]:
    import yaml
    overrides: dict[str, dict] = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not node or not param:
            raise CommandError(f'--set needs NODE.PARAM=VALUE, got {item!r}')
        try:
            overrides.setdefault(node, {})[param] = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise CommandError(f'--set {item!r}: value is not YAML: {err}') from err
    return overrides


def environment_domain() -> int | None:
    """The user's exported ROS_DOMAIN_ID, None when unset or empty; CommandError when it is
    not a domain Fast DDS can open."""
    value = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if not value:
        return None
    if not value.isdigit() or not 0 <= int(value) <= 232:
        raise CommandError(f'ROS_DOMAIN_ID must be 0..232 (Fast DDS limit), got {value!r}; '
                           f'unset it or pass --domain')
    return int(value)


def make_session(args, *, user_domain: bool = False):
    """The session the arguments describe. ``user_domain``: without --domain, the graph goes
    on the exported ROS_DOMAIN_ID (``up``: a ROS user's ``ros2`` CLI in the same shell sees
    it); otherwise, and with neither, on a free domain."""
    from ginko_commander.session import GinkoSession, SessionError
    if args.domain is not None and not 0 <= args.domain <= 232:
        raise CommandError(f'--domain must be 0..232 (Fast DDS limit), got {args.domain}')
    domain, source = args.domain, '--domain'
    if domain is None and user_domain:
        domain, source = environment_domain(), 'ROS_DOMAIN_ID'
    if args.params is not None and not args.params.is_file():
        raise CommandError(f'--params {args.params}: no such file')
    resume = getattr(args, 'resume', None)
    if resume is not None and args.robot is None:
        raise CommandError('--resume needs --robot FILE: the robot file of the run resumed')
    params = profile_params(args)
    try:
        return GinkoSession(out=run_folder(args.out), domain=domain, domain_source=source,
                            world=args.world,
                            params=params, record=not args.no_record,
                            localhost_only=not args.all_interfaces,
                            overrides=parse_overrides(args.set),
                            cpu_affinity=args.cpu_affinity, robot=args.robot, resume=resume,
                            namespace=namespace_of(args),
                            foxglove=getattr(args, 'foxglove', None))
    except SessionError as err:
        raise CommandError(str(err)) from err


def robot_goal(robot) -> tuple[list[float], list[float]]:
    """An example goal for a robot's sensors: the default goal in x and y, any other value."""
    lower = [-math.inf] * len(robot.sensors)
    upper = [math.inf] * len(robot.sensors)
    for axis, name in enumerate(('x', 'y')):
        if name in robot.sensor_names:
            lower[robot.sensor_names.index(name)] = DEFAULT_GOAL[0][axis]
            upper[robot.sensor_names.index(name)] = DEFAULT_GOAL[1][axis]
    return lower, upper


def goal_words(lower, upper) -> str:
    """--goal's numbers, ``inf`` and ``-inf`` as written on the command line."""
    return ' '.join(f'{v:g}' for v in list(lower) + list(upper))


def cli_lines(domain: int, robot=None, namespace: str = '') -> str:
    lo, hi = DEFAULT_GOAL if robot is None else robot_goal(robot)
    ns = namespace
    ginko = f' --namespace {ns.lstrip("/")}' if ns else ''
    if robot is not None:
        yaml_lo, yaml_hi = ('[' + ', '.join(f'{v:g}'.replace('inf', '.inf') for v in bounds)
                            + ']' for bounds in (lo, hi))
        return '\n'.join([
            f'In another shell (the goal: one lower bound per sensor '
            f'{list(robot.sensor_names)}, then one upper bound each):',
            f'  eval "$(scripts/ginko env --domain {domain})"',
            f'  ros2 action send_goal --feedback {ns}/ginko/navigate '
            f'ginko_msgs/action/NavigateToRegion "{{goal_lower: {yaml_lo}, goal_upper: '
            f'{yaml_hi}}}"',
            f'  scripts/ginko plan --domain {domain}{ginko} --goal {goal_words(lo, hi)}',
            f'  scripts/ginko navigate --domain {domain}{ginko} --goal {goal_words(lo, hi)}',
        ])
    return '\n'.join([
        'In another shell (a full ROS 2 install works too; see README):',
        f'  eval "$(scripts/ginko env --domain {domain})"',
        f'  ros2 service call {ns}/ginko/plan ginko_msgs/srv/Plan '
        f'"{{goal_lower: {lo}, goal_upper: {hi}, start: [1.0, 1.0]}}"',
        f'  ros2 action send_goal --feedback {ns}/ginko/navigate '
        'ginko_msgs/action/NavigateToRegion '
        f'"{{goal_lower: {lo}, goal_upper: {hi}}}"',
        f'  scripts/ginko plan --domain {domain}{ginko} --goal 8 8 9.5 9.5 --start 1 1',
        f'  scripts/ginko navigate --domain {domain}{ginko} --goal 8 8 9.5 9.5',
    ])


def find_domain(domain: int | None, namespace: str = '') -> int:
    """The domain of the graph to talk to: --domain, ROS_DOMAIN_ID, or the newest run's (in
    ``namespace``)."""
    if domain is not None:
        if not 0 <= domain <= 232:
            raise CommandError(f'--domain must be 0..232, got {domain}')
        return domain
    if os.environ.get('ROS_DOMAIN_ID', '').isdigit():
        return int(os.environ['ROS_DOMAIN_ID'])
    sessions = sorted((ROOT / 'runs').glob('*/session.json'), key=lambda p: p.stat().st_mtime)
    for path in reversed(sessions):
        info = json.loads(path.read_text())
        if info.get('namespace', '') == namespace:
            return int(info['domain'])
    raise CommandError('no --domain given, ROS_DOMAIN_ID unset and no run found: start '
                       '`scripts/ginko up` first')


def accept_infinite_bounds(parser) -> None:
    """Let ``--goal 8 8 -inf -inf 9.5 9.5 inf inf`` parse: argparse takes ``-inf`` for an
    option (it knows only digits as negative numbers), so its matcher is widened to infinities
    too. None of our options looks like ``-inf``."""
    import re
    parser._negative_number_matcher = re.compile(r'^-(\d+|\d*\.\d+|inf|infinity)$', re.I)


def parse_goal(values: list[float]) -> tuple[list[float], list[float]]:
    """--goal LOWER... UPPER...: the first half are lower bounds, the second upper ones."""
    if not values or len(values) % 2:
        raise CommandError(f'--goal needs lower bounds then upper bounds (an even count), '
                           f'got {len(values)} numbers')
    half = len(values) // 2
    lower, upper = list(values[:half]), list(values[half:])
    for lo, hi in zip(lower, upper):
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise CommandError(f'--goal bounds must satisfy lower <= upper, got {lo} > {hi}')
    return lower, upper
