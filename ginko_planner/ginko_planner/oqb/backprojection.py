"""The OQB as the paper defines it (section 3), and the goal regions plans lead into.

The OQB of a goal region R_g with respect to a characteristic region R_c is the intersection of
R_c with the extension of R_g in the inverse direction of R_c's qualitative behaviour, read per
sensor ("orthogonally"): an increasing sensor extends the goal to (-inf, upper], a decreasing one
to [lower, +inf), a constant one keeps [lower, upper]. So the OQB stays a box, and a diagonal
behaviour may qualify the whole region, as the paper says (``backproject``).

Read literally, the OQB of a far region promises to carry the robot through whatever lies between
the region and the goal, obstacles included: on a correct model of the default world the
shortest literal plan from (1, 1) is "up, then right" straight through obstacle B. The planner
therefore offers three readings (``oqb=``):

- ``'sweep'`` (default, ours): the subgoal swept back through the action's regions of one
  behaviour until an obstruction (``ginko_planner.oqb.sweep``), for behaviours that change one
  sensor or several at once.
- ``'contact'`` (ours): per region, and the region must meet the subgoal (a chain of regions
  becomes a chain of plan steps; sound, but plans grow with the number of regions crossed).
- ``'paper'``: per region, literally as written.

>>> from ginko_learner.regions import CharacteristicRegion
>>> left = CharacteristicRegion('move_left', 0, Box((2.0, 0.0), (6.0, 4.0)), (-1, 0))
>>> backproject(Box((0.0, 1.0), (3.0, 2.0)), left)
Box(lower=(2.0, 1.0), upper=(6.0, 2.0))
"""
from __future__ import annotations

from typing import Sequence

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidBoxError
from ginko_learner.regions import CharacteristicRegion
from ginko_planner.errors import InvalidGoalError


def goal_box(lower: Sequence[float], upper: Sequence[float]) -> Box:
    """A goal region from two bound sequences, raising InvalidGoalError on bad bounds.

    Raises:
        InvalidGoalError: NaN bounds, lower > upper, different lengths or no dimensions.
    """
    try:
        return Box(tuple(float(v) for v in lower), tuple(float(v) for v in upper))
    except (InvalidBoxError, TypeError, ValueError) as err:
        raise InvalidGoalError(f'invalid goal region: {err}') from err


def backproject(goal: Box, region: CharacteristicRegion, *, contact: bool = False) -> Box | None:
    """The OQB of ``goal`` with respect to ``region`` (the paper's definition), or None.

    Per sensor the goal is extended against the behaviour: +1 -> (-inf, goal.upper],
    -1 -> [goal.lower, +inf), 0 -> [goal.lower, goal.upper]; the OQB is the region's box
    intersected with that extension. An all-zero behaviour makes no progress: no OQB.

    Args:
        goal: the (sub)goal region.
        region: a characteristic region of some action.
        contact: also require the region to meet the goal (closed boxes; touching counts), so
            that travel from the OQB stays inside the region until the goal is entered.

    Returns:
        The OQB box, or None when the behaviour is all zero, the intersection is empty, or
        (with ``contact``) the region does not meet the goal.
    """
    box = region.box
    if len(region.behaviour) != box.dim or goal.dim != box.dim:
        raise DimensionMismatchError(
            f'region {region.action}#{region.id} has a {box.dim}-D box and a '
            f'{len(region.behaviour)}-sensor behaviour; the goal has {goal.dim} dimensions')
    if not any(region.behaviour):
        return None
    if contact and goal.intersect(box) is None:
        return None
    lower = []
    upper = []
    for b, rlo, rhi, glo, ghi in zip(region.behaviour, box.lower, box.upper,
                                      goal.lower, goal.upper):
        lower.append(max(rlo, glo) if b <= 0 else rlo)
        upper.append(min(rhi, ghi) if b >= 0 else rhi)
    if any(lo > hi for lo, hi in zip(lower, upper)):
        return None
    return Box(tuple(lower), tuple(upper))
