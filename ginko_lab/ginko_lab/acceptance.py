"""The experiment's acceptance criteria per world (issues 7 and 19), each with its measured value,
its target, its verdict and, when missed, by how much.

The targets are ours (the paper reports no numbers): the misclassification rate falls at least
10x from the first 1,000 steps to the last 5,000 on the default world and 5x on the others;
the decay test is significant after accounting for overdispersion (``decay_p_value_quasi``);
the regions grow; with GINKO's navigator (learning on) at least 95 % of the tasks reach their
goal and the learned model takes fewer action steps than the initial one on the same tasks.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional

if TYPE_CHECKING:
    from ginko_sim.world import World

__all__ = ['ACCEPT_FALL', 'ACCEPT_FALL_DEFAULT', 'ACCEPT_NAV', 'ACCEPT_P', 'NOISE_TOLERANCE',
           'acceptance', 'fall_target']

ACCEPT_FALL_DEFAULT = 10.0
"""The fall asked of the default world (issue 7)."""
ACCEPT_FALL = 5.0
"""The fall asked of every other world (issue 19)."""
ACCEPT_P = 0.01
ACCEPT_NAV = 0.95
NOISE_TOLERANCE = 0.03  # "within a few points" of the noise floor

NAVIGATOR = ('GINKO\'s navigator, learning on (ginko_planner.navigation.Navigator; offline in '
             'the pure simulator, from the initial and from the learned model, same tasks)')


def fall_target(world_name: str) -> float:
    """How many times the rate must fall on this world."""
    return ACCEPT_FALL_DEFAULT if world_name == 'default' else ACCEPT_FALL


def _entry(value: Any, target: Any, passed: bool, miss: Optional[str]) -> dict[str, Any]:
    return {'value': value, 'target': target, 'pass': bool(passed),
            'miss': None if passed else miss}


def acceptance(data: dict[str, Any], world: World) -> dict[str, Any]:
    """The acceptance criteria of ``world`` on a report's numbers (report.json's keys)."""
    target = fall_target(world.name)
    fall = data['misclassification_fall']
    first, last = data['misclassification_first_1000'], data['misclassification_last_5000']
    falls = bool(first > 0 and (last == 0 or first / last >= target))
    value = fall if fall is not None else ('inf' if last == 0 and first > 0 else None)
    out: dict[str, Any] = {
        'rate_falls': _entry(value, target, falls, (
            f'falls {fall:.2f}x, {target / fall:.2f}x short of {target:g}x (the last rate '
            f'{last:.4g} would have to be {first / target:.4g})' if fall and fall > 0 else
            f'does not fall ({first:.4g} -> {last:.4g}); {target:g}x asked')),
    }
    p = data.get('decay_p_value_quasi')
    decays = data['decay_rate'] is not None and data['decay_rate'] > 0
    out['decay_p_quasi_below_0.01'] = _entry(
        p, ACCEPT_P, p is not None and p < ACCEPT_P and decays,
        'too little data to judge the decay' if p is None else
        ('the fitted rate does not fall' if not decays else
         f'p = {p:.3g}, {p / ACCEPT_P:.3g}x the {ACCEPT_P:g} asked'))
    grow = data['regions_final'] - data['regions_initial']
    out['regions_grow'] = _entry([data['regions_initial'], data['regions_final']], None,
                                 grow > 0, f'{grow:+.1f} regions')
    nav = data['nav_success_learned']
    if nav is not None:
        src = data.get('nav_success_learned_source')
        entry = _entry(nav, ACCEPT_NAV, nav >= ACCEPT_NAV,
                       f'{100 * nav:.1f} % reached, {100 * (ACCEPT_NAV - nav):.1f} points '
                       f'short of {100 * ACCEPT_NAV:.0f} %')
        entry['executor'] = _EXECUTORS.get(str(src), src)
        out['nav_learned_at_least_95'] = entry
    learned, initial = data.get('nav_steps_learned'), data.get('nav_steps_initial')
    if learned is not None and initial is not None:
        entry = _entry([learned, initial], None, learned < initial,
                       f'{learned:.1f} action steps per task with the learned model, '
                       f'{learned - initial:+.1f} against the initial model\'s {initial:.1f}')
        entry['executor'] = NAVIGATOR
        out['nav_fewer_steps_learned'] = entry
    if data['noise_floor'] is not None:
        gap = last - data['noise_floor']
        out['near_noise_floor'] = _entry([last, data['noise_floor']], NOISE_TOLERANCE,
                                         gap <= NOISE_TOLERANCE,
                                         f'{gap:.4f} above the floor, {NOISE_TOLERANCE} allowed')
    out['paper_setting'] = (world.name == 'default' and len(data['seeds']) >= 5
                            and data['steps_analysed'] >= 20000)
    return out


_EXECUTORS = {
    'live': 'GINKO\'s navigator, learning on, in the live graph (/ginko/navigate; the run\'s '
            'own tasks)',
    'navigator': NAVIGATOR,
    'offline': 'the fixed learned model, plans with patch plans, no learning (the paper\'s '
               'executor; GINKO\'s navigator not installed)',
}
