"""Shared fixtures: a private ROS domain per test, localhost-only discovery."""
from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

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


def _hypothesis_profile() -> None:
    """No per-example deadline: CI shares two cores with the graph tests' node processes."""
    try:
        from hypothesis import settings
    except ImportError:
        return
    settings.register_profile('ginko', deadline=None)
    settings.load_profile('ginko')


_hypothesis_profile()
