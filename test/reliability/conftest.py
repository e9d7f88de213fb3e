"""Fixtures of the reliability tests (`bag_kit`); `ginko_up`, `ginko_up_on` and `more_domains`
are the root conftest's (test/conftest.py), the process helpers are helpers.processes.
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from helpers import streams


@pytest.fixture(scope='session')
def bag_kit() -> SimpleNamespace:
    """A typestore for helpers.streams' bags, ginko_lab.offline's write_offline_run and a small
    recorded wander."""
    from ginko_lab.offline import write_offline_run

    return SimpleNamespace(store=streams.typestore(),
                           recording=streams.record(streams.wander_events(400, 5)),
                           write_offline_run=write_offline_run)
