"""ginko_msgs is a proper rosidl interface package, installed where ROS tools look for it."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PEER = Path(__file__).with_name('interface_peer.py')
INTERFACES = sorted(
    f'{kind}/{p.stem}' for kind in ('msg', 'srv', 'action')
    for p in (REPO / 'ginko_msgs' / kind).glob(f'*.{kind}'))


def _prefix() -> Path:
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if (Path(entry) / 'share' / 'ginko_msgs').is_dir():
            return Path(entry)
    pytest.fail('ginko_msgs is in no prefix of AMENT_PREFIX_PATH')


def test_install_prefix_holds_ament_index_entry_and_plan_srv():
    prefix = _prefix()
    marker = prefix / 'share/ament_index/resource_index/rosidl_interfaces/ginko_msgs'
    assert marker.is_file()
    listed = set(marker.read_text().split())
    for name in INTERFACES:
        assert f'{name}.idl' in listed, name
    assert (prefix / 'share/ginko_msgs/srv/Plan.srv').is_file()
    assert (prefix / 'share/ament_index/resource_index/packages/ginko_msgs').is_file()


def test_every_interface_imports_with_its_type_hash():
    import importlib
    for name in INTERFACES:
        kind, stem = name.split('/')
        module = importlib.import_module(f'ginko_msgs.{kind}')
        cls = getattr(module, stem)
        assert cls.__name__ == stem
    from ginko_msgs.srv import Plan
    assert [f for f in Plan.Request.get_fields_and_field_types()][:3] == [
        'goal_lower', 'goal_upper', 'start']
    assert {'success', 'message', 'steps'} <= set(Plan.Response.get_fields_and_field_types())


def test_plan_request_fields_are_yaml_expressible():
    """What `ros2 service call /ginko/plan ginko_msgs/srv/Plan '{...}'` would set."""
    import yaml
    from ginko_msgs.srv import Plan
    data = yaml.safe_load('{goal_lower: [8.0, 8.0], goal_upper: [9.5, 9.5], start: [1.0, 1.0]}')
    request = Plan.Request(**data)
    assert list(request.goal_upper) == [9.5, 9.5]
    box = yaml.safe_load('{lower: [-.inf, 0.0], upper: [.inf, 1.0]}')
    from ginko_msgs.msg import Box
    b = Box(**box)
    assert math.isinf(b.lower[0]) and b.upper[1] == 1.0


@pytest.mark.ros
def test_every_service_and_action_type_crosses_processes(ros_env):
    server = subprocess.Popen([sys.executable, str(PEER), 'serve'], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert server.stdout.readline().strip() == 'ready', server.stderr.read()
        out = subprocess.run([sys.executable, str(PEER), 'call'], env=ros_env,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        results = json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
    for name in ('Plan', 'Classify', 'GetModel', 'Relearn', 'Reset', 'GetWorld',
                 'ExecuteAction', 'Assist'):
        assert results[name]['success'] is True, (name, results[name])
        assert results[name]['message'] == f'{name} ok'
    assert results['Plan']['steps'] == ['move_up']
    assert results['Plan']['oqb_lower'][0] == -math.inf
    assert abs(results['Classify']['purity'] - 6 / 7) < 1e-12
    nav = results['NavigateToRegion']
    assert nav['success'] and nav['steps_taken'] == 3 and nav['final'] == [8.0, 8.0]
    assert nav['feedback'] == ['executing']
