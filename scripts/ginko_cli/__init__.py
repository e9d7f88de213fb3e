"""The commands of scripts/ginko. Each command is a module here with `add_arguments(parser)` and
`run(args) -> int`; add one by adding a module and a line to COMMANDS."""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one-line help). Modules are imported only when their command runs, so a
# command starts fast and `scripts/ginko --help` works before the project is set up.
COMMANDS: dict[str, tuple[str, str]] = {
    'setup': ('setup_cmd', 'set the project up (.venv, ROS 2 Jazzy wheels, colcon build); '
              'idempotent'),
    'test': ('test_cmd', 'run the whole test suite with pytest (extra arguments go to pytest)'),
    'env': ('env_cmd', 'print shell lines to eval for the same environment: '
            'eval "$(scripts/ginko env)"'),
    'up': ('up_cmd', 'start the node graph on a private domain and supervise it until Ctrl-C'),
    'run': ('run_cmd', 'the main job: up, wander (the paper\'s experiment), navigate, summarise'),
    'plan': ('plan_cmd', 'ask /ginko/plan of a running graph for a plan (no ROS install needed)'),
    'navigate': ('navigate_cmd', 'send a /ginko/navigate goal to a running graph and follow it'),
    'relearn': ('relearn_cmd', 'learn a recorded bag again offline, with its own or another '
                'strategy; writes the model and pictures (no ROS needed)'),
    'bag': ('bag_cmd', 'bag info PATH (what `ros2 bag info` prints) and bag repair PATH '
            '(mend a killed recording)'),
    'replay': ('replay_cmd', 'publish a bag\'s configurations and actions onto a running graph, '
               'as `ros2 bag play` would'),
    'report': ('report_cmd', 'the paper\'s experiment as report.md, report.json and figures '
               'from run folders or bags (several: seeds pooled)'),
    'ablation': ('ablation_cmd', 'the 2x2x2 strategy ablation (and the planner cost) on real '
                 'graphs in parallel: one table, markdown and CSV'),
}


class CommandError(Exception):
    """A user error in a command: printed as one line, exit code 2."""


def usage() -> str:
    width = max(len(n) for n in COMMANDS)
    lines = ['usage: scripts/ginko <command> [args]', '',
             'GINKO: learning conditional effects of actions, and planning with them, on ROS 2.',
             '', 'commands:']
    lines += [f'  {name:<{width}}  {text}' for name, (_, text) in COMMANDS.items()]
    lines += ['', 'scripts/ginko <command> --help tells more.']
    return '\n'.join(lines)


def dispatch(argv: list[str]) -> int:
    if not argv or argv[0] in ('help', '-h', '--help'):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f'ginko: unknown command {name!r}\n\n{usage()}', file=sys.stderr)
        return 2
    module = importlib.import_module(f'ginko_cli.{COMMANDS[name][0]}')
    if getattr(module, 'PASSTHROUGH', False):
        return module.run(rest)
    parser = argparse.ArgumentParser(prog=f'scripts/ginko {name}', description=COMMANDS[name][1])
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return module.run(args)
    except CommandError as err:
        print(f'ginko {name}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
