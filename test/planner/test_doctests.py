"""The examples in the planning and monitoring cores' docstrings run and hold."""
from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize('name', ['ginko_planner.oqb.backprojection', 'ginko_planner.oqb.search',
                                  'ginko_planner.extremes',
                                  'ginko_monitor.monitors', 'ginko_monitor.explorer'])
def test_docstring_examples_hold(name):
    result = doctest.testmod(importlib.import_module(name))
    assert result.failed == 0
    assert result.attempted > 0
