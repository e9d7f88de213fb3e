"""Shared fixtures: a private ROS domain per test, localhost-only discovery, and
`scripts/ginko up` started as a user would (on that domain, stopped at the end)."""
from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

REPO = Path(__file__).resolve().parents[1]

# Domains 1..232 are usable with Fast DDS; each pytest process takes its own band so that
# parallel runs (CI, a developer's second shell) do not talk to each other.
_BASE = int(os.environ.get('GINKO_TEST_DOMAIN_BASE', str(20 + (os.getpid() % 9) * 22)))
_counter = itertools.count()


def next_domain() -> int:
    """A fresh domain id in this process's band of 22."""
    return _BASE + next(_counter) % 22


@pytest.fixture
def ros_domain() -> int:
    """A ROS domain id no other test of this run uses at the same time."""
    return next_domain()


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for child processes: this test's private domain, localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def python() -> str:
    """The interpreter the tests run with (the project's venv)."""
    return sys.executable


@pytest.fixture
def more_domains(ros_domain: int) -> Callable[[], int]:
    """Further domains from this process's band, distinct from ``ros_domain``."""

    def take() -> int:
        domain = next_domain()
        assert domain != ros_domain and domain <= 232, domain
        return domain

    return take


class Graph:
    """An in-test rclpy node on a private context and the test's domain: the peer that talks to
    the node processes a test starts."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('ginko_test_graph', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Callable[[], object], timeout: float,
                   what: str | None = None) -> bool:
        """Spin until ``condition()``; whether it held. With ``what``, fail the test naming it
        after ``timeout`` s instead."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                if what is not None:
                    pytest.fail(f'timed out after {timeout} s waiting for {what}')
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def lossy_service(self, srv_type, name: str, answer: Callable, lost: int = 1
                      ) -> list[tuple[float, object]]:
        """A service whose first ``lost`` requests are never answered, as a lost answer looks to
        its client; ``answer(request, response)`` fills the others. Returns every request as it
        comes in, with its time (monotonic)."""
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.task import Future

        asked: list[tuple[float, object]] = []

        async def serve(request, response):
            asked.append((time.monotonic(), request))
            if len(asked) <= lost:
                await Future()  # never done
            return answer(request, response)

        # reentrant: an unanswered request must not hold up the node's other callbacks
        self.node.create_service(srv_type, name, serve, callback_group=ReentrantCallbackGroup())
        return asked

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def graph(ros_domain: int, monkeypatch: pytest.MonkeyPatch) -> Iterator[Graph]:
    """A test node on the same private domain as ``ros_env``, localhost discovery only."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain))
    g = Graph(ros_domain)
    yield g
    g.close()


class UpProcess:
    """A running `scripts/ginko up` and what it printed."""

    def __init__(self, domain: int, out: Path, env: dict, extra: list[str] = ()) -> None:
        self.domain, self.out = domain, out
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [str(REPO / 'scripts' / 'ginko'), 'up', '--domain', str(domain), '--out', str(out),
             *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_ready(self, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(line.startswith('GINKO is up') for line in self.lines):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError('scripts/ginko up did not become ready:\n' + '\n'.join(self.lines))

    def session(self) -> dict:
        return json.loads((self.out / 'session.json').read_text())

    def stop(self, timeout: float = 60.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return -9


@pytest.fixture
def ginko_up(ros_env, ros_domain, tmp_path) -> Iterator[Callable[..., UpProcess]]:
    """``start(*extra, name='run')``: `scripts/ginko up` on the test's domain into
    tmp_path/<name>, waited for until ready; every one is stopped at teardown."""
    started: list[UpProcess] = []

    def start(*extra: str, name: str = 'run') -> UpProcess:
        up = UpProcess(ros_domain, tmp_path / name, ros_env, list(extra))
        started.append(up)
        up.wait_ready()
        return up

    yield start
    for up in started:
        up.stop()


@pytest.fixture
def ginko_up_on(tmp_path: Path) -> Iterator[Callable[..., UpProcess]]:
    """``start(domain, name, env, *extra)``: `scripts/ginko up --domain DOMAIN` into
    tmp_path/<name>, with exactly the environment given (not waited for: call ``wait_ready``);
    every one is stopped at teardown."""
    started: list[UpProcess] = []

    def start(domain: int, name: str, env: dict, *extra: str) -> UpProcess:
        up = UpProcess(domain, tmp_path / name, dict(env), list(extra))
        started.append(up)
        return up

    yield start
    for up in started:
        up.stop()


def _hypothesis_profile() -> None:
    """No per-example deadline: CI shares two cores with the graph tests' node processes."""
    try:
        from hypothesis import settings
    except ImportError:
        return
    settings.register_profile('ginko', deadline=None)
    settings.load_profile('ginko')


_hypothesis_profile()
