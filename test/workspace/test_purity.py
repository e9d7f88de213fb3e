"""Every pure module of every package imports without ROS: no rclpy, no messages, no rosidl.

The pure modules are found by walking the packages' sources; the node and ROS modules are the
explicit list ``ROS_MODULES`` below, each with the reason it needs ROS. A new module is pure
unless it is added there. Each module is imported alone in a fresh process, so one module's
imports cannot hide another's. The rule is ours (docs/development.md), after py_trees' split of
a pure library and a thin ROS layer.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ('ginko_adapter', 'ginko_bag', 'ginko_commander', 'ginko_lab', 'ginko_learner',
            'ginko_monitor', 'ginko_planner', 'ginko_ros', 'ginko_sim')

# The modules that may import ROS, and why. Nothing else may.
ROS_MODULES = {
    'ginko_adapter.adapter_node': 'the adapter node',
    'ginko_adapter.conversions': 'robot messages <-> core types',
    'ginko_bag.conversions': 'recorder messages <-> core types',
    'ginko_bag.foxglove_node': 'the Foxglove live-view node',
    'ginko_bag.recorder_node': 'the recorder node',
    'ginko_commander': 're-exports GinkoCommander and GinkoSession',
    'ginko_commander.errors': 'importing it runs the package\'s __init__ (GinkoCommander)',
    'ginko_commander.liveness': 'importing it runs the package\'s __init__ (GinkoCommander)',
    'ginko_commander.commander': 'an rclpy client of the graph',
    'ginko_commander.experiment': 'drives the graph through GinkoSession',
    'ginko_commander.player': 'publishes recorded experiences over ROS',
    'ginko_commander.robot_run': 'runs the graph on a robot through GinkoSession',
    'ginko_commander.session': 'starts and talks to the node processes',
    'ginko_learner.conversions': 'learner messages <-> core types',
    'ginko_learner.learner_node': 'the learner node',
    'ginko_monitor.conversions': 'monitor messages <-> core types',
    'ginko_monitor.explorer_node': 'the explorer node',
    'ginko_monitor.monitor_node': 'the monitor node',
    'ginko_planner.conversions': 'planner messages <-> core types',
    'ginko_planner.lockstep': 'the planner node\'s lock-step ROS client',
    'ginko_planner.planner_node': 'the planner node',
    'ginko_ros.qos': 'rclpy QoS profiles',
    'ginko_sim.client': 'an rclpy client of the simulator',
    'ginko_sim.conversions': 'simulator messages <-> core types',
    'ginko_sim.sim_node': 'the simulator node',
    'ginko_sim.standard_interfaces': 'the simulator\'s standard ROS topics',
}
# Left out of sys.modules by every pure module: ROS, the CLI, and plotting (pictures are drawn
# on request, so `import` never pays for matplotlib).
ALWAYS_OUT = ('matplotlib', 'ginko_cli')
# What particular modules must leave out besides (what their own tests asserted before).
ALSO_OUT = {'ginko_lab.analysis': ('scipy',)}


def is_ros(top: str) -> bool:
    """Whether a top-level module name is ROS: rclpy, rcl/rmw/rosidl, or an interface package."""
    return (top in ('rclpy', 'rpyutils') or top.startswith(('rcl_', 'rmw', 'rosidl'))
            or top.endswith(('_msgs', '_srvs', '_interfaces')))


def modules(package: str) -> list[str]:
    """Every module of a package's sources (``<pkg>/<pkg>/**.py``), subpackages included."""
    root = REPO / package / package
    names = []
    for path in sorted(root.rglob('*.py')):
        parts = path.relative_to(REPO / package).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        names.append('.'.join(parts))
    return names


ALL = [name for package in PACKAGES for name in modules(package)]
PURE = [name for name in ALL if name not in ROS_MODULES]

# Each module is imported in a process of its own, forked from an interpreter that has imported
# only the standard library and PRELOAD (pure, and what nearly every module imports): the same
# check as a new interpreter per module, without paying for numpy's import 130 times.
PRELOAD = ('numpy', 'yaml')
PROBE = """
import json, os, sys
for name in sys.argv[1].split(','):
    __import__(name)
print(json.dumps({'': sorted(sys.modules)}), flush=True)
for name in sys.argv[2].split(','):
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            __import__(name)
            out = {name: sorted(sys.modules)}
        except BaseException as err:
            out = {name: 'error: ' + repr(err)}
        with os.fdopen(w, 'w') as f:
            f.write(json.dumps(out))
        os._exit(0)
    os.close(w)
    with os.fdopen(r) as f:
        text = f.read()
    _, status = os.waitpid(pid, 0)
    print(text or json.dumps({name: f'error: exit status {status}, no output'}), flush=True)
"""


@pytest.fixture(scope='module')
def imported() -> dict[str, list[str]]:
    """``sys.modules`` after importing each module alone (and, under '', the preloaded ones)."""
    done = subprocess.run([sys.executable, '-c', PROBE, ','.join(PRELOAD), ','.join(ALL)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    result: dict[str, list[str]] = {}
    for line in done.stdout.splitlines():
        result.update(json.loads(line))
    return result


def imported_by(imported: dict[str, list[str]], name: str) -> list[str]:
    """``sys.modules`` after importing ``name``; fails with the error if the import raised."""
    modules = imported[name]
    assert not isinstance(modules, str), f'importing {name} failed: {modules}'
    return modules


def unwanted(name: str, imported: list[str]) -> list[str]:
    """Which of ``imported`` a pure module ``name`` must not bring in."""
    out = ALWAYS_OUT + ALSO_OUT.get(name, ())
    return sorted(m for m in imported if is_ros(m.split('.')[0]) or m.split('.')[0] in out)


def test_the_preloaded_modules_are_pure(imported):
    assert unwanted('', imported['']) == []


@pytest.mark.parametrize('name', PURE)
def test_importing_a_pure_module_leaves_ros_out_of_sys_modules(imported, name):
    bad = unwanted(name, imported_by(imported, name))
    assert bad == [], f'{name} imports {bad[:10]}: make it pure or list it in ROS_MODULES'


@pytest.mark.parametrize('name', sorted(ROS_MODULES))
def test_every_listed_ros_module_exists_and_does_import_ros(imported, name):
    """The list is honest: a module that is pure after all belongs in PURE (and the check that
    the pure modules rely on finds ROS where it is)."""
    assert name in ALL, f'{name} is listed in ROS_MODULES but is not a module of the packages'
    assert [m for m in imported_by(imported, name) if is_ros(m.split('.')[0])] != [], (
        f'{name} imports no ROS: take it out of ROS_MODULES')


def test_the_walk_finds_every_package_and_the_lab_has_its_modules():
    tops = {name.split('.')[0] for name in ALL}
    assert tops == set(PACKAGES)
    assert {'ginko_lab', 'ginko_lab.runs', 'ginko_lab.relearn', 'ginko_lab.replay',
            'ginko_lab.tasks', 'ginko_lab.analysis', 'ginko_lab.report', 'ginko_lab.ablation',
            'ginko_lab.offline', 'ginko_lab.experiences'} <= set(PURE)
    assert {'ginko_learner.pls', 'ginko_learner.memory', 'ginko_learner.memory.region_memory',
            'ginko_planner.oqb', 'ginko_planner.oqb.search', 'ginko_planner.navigation',
            'ginko_monitor.monitors', 'ginko_bag.reader', 'ginko_ros.cdr',
            'ginko_adapter.robot_file', 'ginko_sim.physics'} <= set(PURE)


@pytest.mark.parametrize('top, ros', [
    ('rclpy', True), ('rcl_interfaces', True), ('rosidl_runtime_py', True), ('rmw', True),
    ('ginko_msgs', True), ('std_msgs', True), ('tf2_msgs', True), ('std_srvs', True),
    ('builtin_interfaces', True), ('rosbags', False), ('numpy', False), ('ginko_ros', False),
    ('mcap', False), ('ginko_learner', False)])
def test_ros_names_are_told_from_pure_ones(top, ros):
    assert is_ros(top) is ros
