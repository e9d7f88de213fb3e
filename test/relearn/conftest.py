"""Fixtures of the relearn tests: a recorded wander, its bag, a typestore (the helpers they are
made with are helpers.streams)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from helpers import streams
from helpers.streams import Recording


@pytest.fixture(scope='session')
def typestore() -> Any:
    """Jazzy's types plus ginko_msgs, built from the installed .msg files."""
    return streams.typestore()


@pytest.fixture(scope='session')
def recording() -> Recording:
    """A 3,000-step wander with resets, rejected commands and two relearn requests."""
    events = streams.wander_events(3000, 7, reset_every=700, fail_every=200, relearn_at={
        1200: {'repartitioning': 'complete', 'consistency': '', 'boundary': 'liberal',
               'action': ''},
        2100: {'repartitioning': 'incremental', 'consistency': '', 'boundary': '',
               'action': 'move_up'}})
    return streams.record(events)


@pytest.fixture
def bag_of_recording(tmp_path: Path, typestore: Any, recording: Recording) -> Path:
    """The recording as a run folder: <run>/bag, with the world's obstacles."""
    return streams.write_bag(tmp_path / 'run' / 'bag', typestore, recording.stream,
                             chunk_size=64 * 1024, world=True)


def pytest_configure(config: pytest.Config) -> None:
    """rosbags' parser dependency (lark) imports deprecated re modules; not our concern here."""
    config.addinivalue_line('filterwarnings', 'ignore::DeprecationWarning:lark.*')
