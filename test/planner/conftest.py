"""Fixtures of the planner tests: the exact default world, a stand-in tree learner, a correct
and an inadequate model (made by helpers.planner_world)."""
from __future__ import annotations

from typing import Callable

import pytest

from ginko_learner.regions import CharacteristicRegion
from helpers.planner_world import ExactWorld, TreeLearner, correct_model, initial_model


@pytest.fixture
def default_world() -> Callable[..., ExactWorld]:
    """Factory of exact default worlds: ``default_world(start, block=False)``."""
    return ExactWorld


@pytest.fixture
def tree_learner() -> Callable[[], TreeLearner]:
    """Factory of stand-in tree learners starting from the inadequate initial model."""
    return TreeLearner


@pytest.fixture
def world_model() -> dict[str, list[CharacteristicRegion]]:
    """A correct hand-written model of the default world."""
    return correct_model()


@pytest.fixture
def inadequate_model() -> dict[str, list[CharacteristicRegion]]:
    """Each action one region covering everything with its nominal behaviour."""
    return initial_model()
