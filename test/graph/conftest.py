"""Start `scripts/ginko up` as a user would, on a private domain, and stop it at the end."""
from __future__ import annotations

import json
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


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
def ginko_up(ros_env, ros_domain, tmp_path):
    started: list[UpProcess] = []

    def start(*extra: str) -> UpProcess:
        up = UpProcess(ros_domain, tmp_path / 'run', ros_env, list(extra))
        started.append(up)
        up.wait_ready()
        return up

    yield start
    for up in started:
        up.stop()
