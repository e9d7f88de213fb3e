"""Errors of GINKO's monitoring core: each says what was wrong and what was expected."""
from __future__ import annotations

from ginko_learner.errors import GinkoError


class MonitorError(GinkoError):
    """Base of every error the plan monitors and the explorer raise."""


class InvalidMonitorInputError(MonitorError, ValueError):
    """A configuration, plan index or parameter a monitor cannot use."""


class PlanFinishedError(MonitorError, RuntimeError):
    """A monitor was updated after its plan had reached the goal or failed."""
