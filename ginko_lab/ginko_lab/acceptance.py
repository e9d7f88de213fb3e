"""The experiment's acceptance criteria (issue 7), each with its measured value and verdict."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ginko_sim.world import World

__all__ = ['ACCEPT_FALL', 'ACCEPT_NAV', 'ACCEPT_P', 'NOISE_TOLERANCE', 'acceptance']

ACCEPT_FALL = 10.0
ACCEPT_P = 0.01
ACCEPT_NAV = 0.95
NOISE_TOLERANCE = 0.03  # "within a few points" of the noise floor


def acceptance(data: dict[str, Any], world: World) -> dict[str, Any]:
    """Issue 7's acceptance criteria, each with its measured value and verdict."""
    fall = data['misclassification_fall']
    first, last = data['misclassification_first_1000'], data['misclassification_last_5000']
    out: dict[str, Any] = {
        'rate_falls_10x': {'value': fall if fall is not None else ('inf' if last == 0 and
                                                                   first > 0 else None),
                           'pass': bool(first > 0 and (last == 0 or first / last >= ACCEPT_FALL))},
        'decay_positive_p_below_0.01': {
            'value': [data['decay_rate'], data['decay_p_value']],
            'pass': bool(data['misclassification']['events'] > 0
                         and (data['decay_rate'] is None or data['decay_rate'] > 0)
                         and not (data['decay_rate'] is None
                                  and not data['misclassification']['decay_rate_unbounded'])
                         and data['decay_p_value'] is not None
                         and data['decay_p_value'] < ACCEPT_P)},
        'regions_grow': {'value': [data['regions_initial'], data['regions_final']],
                         'pass': data['regions_final'] > data['regions_initial']},
    }
    if data['nav_success_learned'] is not None:
        out['nav_learned_at_least_95'] = {'value': data['nav_success_learned'],
                                          'pass': data['nav_success_learned'] >= ACCEPT_NAV}
    if data['nav_success_initial'] is not None:
        out['nav_initial_fails_most'] = {'value': data['nav_success_initial'],
                                         'pass': data['nav_success_initial'] < 0.5}
    if data['noise_floor'] is not None:
        gap = last - data['noise_floor']
        out['near_noise_floor'] = {'value': [last, data['noise_floor']],
                                   'pass': gap <= NOISE_TOLERANCE}
    if data['noise_floor'] is not None:  # issue 7 asks the 10x fall and the test of exact worlds
        for key in ('rate_falls_10x', 'decay_positive_p_below_0.01'):
            out[key]['applies'] = False
    paper_setting = (world.name == 'default' and len(data['seeds']) >= 5
                     and data['steps_analysed'] >= 20000)
    out['paper_setting'] = paper_setting
    return out
