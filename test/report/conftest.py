"""Fixtures for the report tests: small runs made offline (pure simulator, no ROS)."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Callable

import pytest

from helpers import cli


@pytest.fixture
def make_run(tmp_path: Path) -> Callable[..., Path]:
    """Write an offline run folder (journal, session.json, summary.json) under tmp_path."""
    from ginko_lab.offline import write_offline_run

    def make(name: str = 'run', **kwargs) -> Path:
        return write_offline_run(tmp_path / name, **kwargs)

    return make


@pytest.fixture
def ginko() -> Callable[..., subprocess.CompletedProcess[str]]:
    """Run ``scripts/ginko ARGS`` in this environment, output captured (helpers.cli.ginko)."""
    return cli.ginko


def read_json(path: Path) -> dict:
    """A JSON file, strictly (no NaN)."""
    return json.loads(path.read_text(), parse_constant=lambda name: pytest.fail(name))


@pytest.fixture
def load_json() -> Callable[[Path], dict]:
    """Read a JSON file, failing on NaN or infinities."""
    return read_json
