"""Fixtures for the bag tests: bags written offline, and a recorder process (the test graph
node is ``graph`` of test/conftest.py)."""
from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

from helpers import streams

CONFIGURATION = 'ginko_msgs/msg/Configuration'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'


class RecorderProcess:
    """A ``python -m ginko_bag.recorder_node`` child; stopped by PID, never by name."""

    def __init__(self, popen: subprocess.Popen[str], output: Path) -> None:
        self.popen = popen
        self.output = output

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> int:
        """Send ``sig`` and wait for the exit code."""
        if self.popen.poll() is None:
            os.kill(self.popen.pid, sig)
        return self.popen.wait(timeout=timeout)

    def output_text(self) -> str:
        """stdout and stderr after exit."""
        out, err = self.popen.communicate(timeout=5)
        return (out or '') + (err or '')


@pytest.fixture
def start_recorder(ros_env: dict[str, str], python: str,
                   tmp_path: Path) -> Iterator[Callable[..., RecorderProcess]]:
    """Start the recorder node on this test's domain; kills it at teardown if still running."""
    started: list[RecorderProcess] = []

    def start(name: str = 'run', **params: Any) -> RecorderProcess:
        output = tmp_path / name
        args = [python, '-m', 'ginko_bag.recorder_node', '--ros-args',
                '-p', f'output:={output}', '-p', 'status_period:=0.1', '-p', 'poll_period:=0.1']
        for key, value in params.items():
            args += ['-p', f'{key}:={value}']
        popen = subprocess.Popen(args, env=ros_env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        process = RecorderProcess(popen, output)
        started.append(process)
        return process

    yield start
    for process in started:
        if process.popen.poll() is None:
            os.kill(process.popen.pid, signal.SIGKILL)
            process.popen.wait(timeout=10)


@pytest.fixture(scope='session')
def typestore() -> Any:
    """A rosbags typestore with Jazzy's types plus ginko_msgs, built from the installed .msg."""
    return streams.typestore()


@pytest.fixture(scope='session')
def configuration_cdr(typestore: Any) -> Callable[[int], bytes]:
    """Serialize a ginko_msgs/msg/Configuration with ``step`` and ``values = [step, -step]``."""
    import numpy as np

    header = typestore.types['std_msgs/msg/Header']
    stamp = typestore.types['builtin_interfaces/msg/Time']
    cls = typestore.types[CONFIGURATION]

    def make(step: int) -> bytes:
        msg = cls(header=header(stamp=stamp(sec=step, nanosec=0), frame_id='world'), step=step,
                  names=['x', 'y'], values=np.array([float(step), -float(step)]), episode=1)
        return bytes(typestore.serialize_cdr(msg, CONFIGURATION))

    return make


def pytest_configure(config: pytest.Config) -> None:
    """rosbags' parser dependency (lark) imports deprecated re modules; not our concern here."""
    config.addinivalue_line('filterwarnings', 'ignore::DeprecationWarning:lark.*')
