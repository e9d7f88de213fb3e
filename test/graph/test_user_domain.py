"""The user's ROS_DOMAIN_ID (issue #21 item 5): `up` goes on it, refuses it when held."""
from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path

import pytest

from ginko_commander import session as session_module
from ginko_commander.errors import SessionError
from ginko_commander.session import acquire_domain

REPO = Path(__file__).resolve().parents[2]
GINKO = str(REPO / 'scripts' / 'ginko')


@pytest.fixture
def lock_dir(tmp_path, monkeypatch) -> Path:
    """A private lock folder: these tests hold and refuse domains without touching others'."""
    folder = tmp_path / 'locks'
    monkeypatch.setattr(session_module, 'DOMAIN_LOCK_DIR', folder)
    return folder


def test_a_held_domain_is_refused_naming_its_holder_and_source(lock_dir):
    _, held = acquire_domain(50, holder='run folder /runs/first')
    try:
        with pytest.raises(SessionError) as err:
            acquire_domain(50, source='ROS_DOMAIN_ID')
        assert str(err.value) == (
            f'domain 50 (ROS_DOMAIN_ID) is held by another GINKO graph on this machine '
            f'(run folder /runs/first pid {os.getpid()}); pass --domain N, another '
            f'--namespace, or unset ROS_DOMAIN_ID')
        with pytest.raises(SessionError, match=r'choose another with --domain$'):
            acquire_domain(50)
    finally:
        held.close()
    domain, again = acquire_domain(50)  # released: free again
    again.close()
    assert domain == 50


def test_the_lock_is_per_domain_and_namespace(lock_dir):
    _, plain = acquire_domain(50)
    _, robot1 = acquire_domain(50, namespace='/robot1')
    try:
        with pytest.raises(SessionError, match='in namespace /robot1'):
            acquire_domain(50, namespace='robot1')
        acquire_domain(50, namespace='/robot2')[1].close()
    finally:
        plain.close()
        robot1.close()


def test_a_free_choice_skips_domains_any_graph_holds_in_any_namespace(lock_dir):
    _, plain = acquire_domain(42)
    _, spaced = acquire_domain(43, namespace='/robot1')
    try:
        domain, lock = acquire_domain(None, namespace='/robot2')
        lock.close()
        assert domain == 44
        domain, lock = acquire_domain(None)
        lock.close()
        assert domain == 44
    finally:
        plain.close()
        spaced.close()


def _env(domain: str | None) -> dict[str, str]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.pop('ROS_DOMAIN_ID', None)
    if domain is not None:
        env['ROS_DOMAIN_ID'] = domain
    return env


@pytest.mark.parametrize('value', ['abc', '233', '-1'])
def test_up_refuses_an_exported_domain_fast_dds_cannot_open(value, tmp_path):
    out = subprocess.run([GINKO, 'up', '--out', str(tmp_path / 'run')], env=_env(value),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.strip() == (f'ginko up: ROS_DOMAIN_ID must be 0..232 (Fast DDS limit), '
                                  f'got {value!r}; unset it or pass --domain')
    assert 'Traceback' not in out.stdout + out.stderr


@pytest.mark.ros
@pytest.mark.slow
def test_up_goes_on_the_exported_domain_and_a_second_up_there_is_refused(ros_domain,
                                                                           tmp_path):
    env = _env(str(ros_domain))
    first = subprocess.Popen([GINKO, 'up', '--no-record', '--out', str(tmp_path / 'first')],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(line.rstrip('\n') for line in first.stdout),
                     daemon=True).start()
    try:
        deadline = time.monotonic() + 120
        while not any(line.startswith('GINKO is up') for line in lines):
            assert first.poll() is None and time.monotonic() < deadline, '\n'.join(lines)
            time.sleep(0.1)
        assert f'using ROS_DOMAIN_ID={ros_domain} from your environment (--domain N ' \
               f'overrides it)' in lines
        assert any(line.startswith(f'GINKO is up on ROS_DOMAIN_ID={ros_domain} ')
                   for line in lines), lines
        second = subprocess.run([GINKO, 'up', '--no-record', '--out', str(tmp_path / 'second')],
                                env=env, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stdout + second.stderr
        assert (f'error: domain {ros_domain} (ROS_DOMAIN_ID) is held by another GINKO graph on '
                f'this machine (run folder {tmp_path / "first"} pid ') in second.stdout
        assert 'unset ROS_DOMAIN_ID' in second.stdout
        assert not (tmp_path / 'second' / 'logs').exists()  # no node was started
    finally:
        first.terminate()
        assert first.wait(timeout=60) == 0
