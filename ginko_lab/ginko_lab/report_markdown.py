"""report.md: the verdicts first, then the method, the figures and the tables."""
from __future__ import annotations

import math
from typing import Optional, Sequence

from ginko_lab.acceptance import ACCEPT_P, NOISE_TOLERANCE
from ginko_lab.decay import SHAPE_WORDS, DecayJudgement
from ginko_lab.figures import FIGURES
from ginko_lab.runs import Run

__all__ = ['plain_words', 'render_markdown']


def render_markdown(data: dict, mis, rep, runs: Sequence[Run], world,
                    judgement: Optional[DecayJudgement] = None) -> str:
    """report.md: verdicts first, then the method, figures and tables."""
    acc = data['acceptance']
    seeds = data['seeds']
    n = data['steps_analysed']
    lines = [f'# GINKO experiment report: {world.name} world, {len(seeds)} seed(s), '
             f'{n} wander steps each', '']
    lines += [f'Runs: {", ".join(f"`{r.folder}`" for r in runs)}. Seeds: {seeds}. '
              f'Experiences read from the {", ".join(sorted(set(data["source"])))}; learner '
              f'parameters from {", ".join(sorted(set(data["parameters_source"])))}: '
              + ', '.join(f'{k}={v}' for k, v in data['learner'].items()
                          if k in ('repartitioning', 'consistency', 'boundary', 'dead_band',
                                   'passive_interval')) + '.', '']
    found = [band for band, sigma in zip(data.get('dead_band_used', []),
                                         data.get('noise_sigma_found', [])) if sigma]
    if found:
        lines += ['Dead band found from the data (`ginko_learner.noise_band`), per sensor, '
                  'seed by seed: ' + '; '.join(', '.join(f'{v:.3g}' for v in band)
                                              for band in found) + '.', '']
    if any(data['offline']):
        lines += ['> Offline runs (`bench/experiment.py`): the pure simulator driven by the '
                  'explorer\'s seeded `Wanderer`, as `explorer_node` drives `sim_node`, without '
                  'the ROS graph; the learning is the same `RegionMemory`.', '']
    if not acc['paper_setting']:
        lines += ['> Not the acceptance setting of issue 7 (default world, 5 seeds of 20,000 '
                  'steps): the verdicts below are for this run only.', '']

    def verdict(key: str) -> str:
        entry = acc.get(key, {})
        return 'PASS' if entry.get('pass') else f'FAIL: {entry.get("miss")}'

    fit = mis.fit
    lo, hi = fit.ci95
    target = acc['rate_falls']['target']
    lines += ['## Acceptance', '',
              f'Targets of the {world.name} world (ours; the paper gives no numbers): a fall of '
              f'at least {target:g}x, the decay significant after accounting for '
              'overdispersion, the regions growing, and with GINKO\'s navigator at least 95 % '
              'of the tasks reached, in fewer action steps with the learned model than from the '
              'initial one.', '',
              '| criterion | measured | verdict |', '|---|---|---|']
    fall = data['misclassification_fall']
    times = 'inf' if fall is None and mis.last_rate == 0 else _fmt(fall, '.1f')
    lines.append(
        f'| misclassification rate falls >= {target:g}x from the first '
        f'{data["first_window_steps"]} to the last {data["last_window_steps"]} steps (pooled) | '
        f'{_fmt(mis.first_rate)} -> {_fmt(mis.last_rate)} ({times}x) | '
        f'{verdict("rate_falls")} |')
    lines.append(
        f'| the rate decays, p < 0.01 against a constant rate after accounting for '
        f'overdispersion (quasi-Poisson) | b = {_fmt(fit.decay_rate, ".3e")}/step, p = '
        f'{_fmt(data["decay_p_value_quasi"], ".2e")} (dispersion '
        f'{_fmt(data["decay_dispersion"], ".1f")}; Poisson p = {_fmt(fit.p_value, ".2e")}) | '
        f'{verdict("decay_p_quasi_below_0.01")} |')
    lines.append(f'| the region count grows | {data["regions_initial"]:.0f} -> '
                 f'{data["regions_final"]:.1f} (mean over seeds) | {verdict("regions_grow")} |')
    if 'nav_learned_at_least_95' in acc:
        lines.append(f'| after learning, >= 95 % of the navigation tasks reach their goal; '
                     f'executor: {acc["nav_learned_at_least_95"]["executor"]} | '
                     f'{_pct(data["nav_success_learned"])} | '
                     f'{verdict("nav_learned_at_least_95")} |')
    if 'nav_fewer_steps_learned' in acc:
        lines.append(f'| fewer action steps per task with the learned model than from the '
                     f'initial one; executor: {acc["nav_fewer_steps_learned"]["executor"]} | '
                     f'{_fmt(data["nav_steps_learned"], ".1f")} vs '
                     f'{_fmt(data["nav_steps_initial"], ".1f")} (initial: '
                     f'{_pct(data["nav_success_initial_navigator"])} reached) | '
                     f'{verdict("nav_fewer_steps_learned")} |')
    if 'near_noise_floor' in acc:
        lines.append(f'| noisy world: late rate within {NOISE_TOLERANCE:.2f} of the noise floor '
                     f'| {_fmt(mis.last_rate)} vs floor {_fmt(data["noise_floor"])} | '
                     f'{verdict("near_noise_floor")} |')
    lines += ['']
    lines += ['## Method', '',
              'Every run\'s experiences are learned again, in order, by a fresh `RegionMemory` '
              'with the run\'s learner parameters; a step is a *misclassification* when the '
              'behaviour predicted by the region containing the configuration, before learning '
              'from the step, differs from the one observed; a *repartition* step is one after '
              'which some region was repartitioned. Only the wander\'s steps are analysed (the '
              'navigation tasks after it are excluded); runs are cut to the shortest.', '',
              'Events are counted in windows that double in length, [0, 25), [25, 50), '
              '[50, 100), ... (the last one cut at the end), summed over seeds. The rate '
              'lambda(t) = a exp(-b t) is fitted by Poisson maximum likelihood on these counts, '
              'each window\'s expected count being the rate integrated over the window times the '
              'number of seeds; the 95 % interval of b is the profile-likelihood interval and '
              'the test against a constant rate (b = 0) is the likelihood-ratio test, p from '
              'the chi-square distribution with 1 dof. (No R^2: it means nothing on sparse '
              'counts.) Because window counts of real runs vary far more than Poisson counts '
              '(errors come in bursts), the decay is then judged by `ginko_lab.decay` (ours): '
              'the dispersion, a quasi-Poisson test of b = 0, a test of the seeds\' own decay '
              'rates, the exponential\'s goodness of fit against the seeds\' pure error, and '
              'constant, exponential, power-law and two-phase shapes compared by QAIC.', '']
    if data['noise_floor'] is not None:
        lines += [f'The noise floor ({_fmt(data["noise_floor"])}) is the Bayes error over the '
                  f'last {data["last_window_steps"]} steps: from each recorded configuration the '
                  'exact world (no noise, no slip) gives each sensor\'s true change; the '
                  'world\'s sensor noise and, in slip patches, its random progress and drift '
                  'give the probability of each behaviour under the learner\'s dead band, and '
                  'the floor is the mean probability that the observed behaviour is not the '
                  'most probable one. No model can do better on average.', '']
    lines += ['## The paper\'s figure: move_right partitions at steps 25, 50, 100, 200', '',
              f'Seed {seeds[0]}; below them the same at steps 500, 1000, 5000 and at the end of '
              'the run. Regions are coloured by behaviour and drawn up to the sensor '
              'extremes known to the robot (dashed outer rectangle); the actual regions extend '
              'to infinity beyond it. `+`: data where the action moved the robot, dots: where it '
              'did not.', '', f'![partitions]({FIGURES[0]})', '',
              '## Every action at the end', '', f'![final partitions]({FIGURES[1]})', '',
              '## Misclassification rate', '', f'![misclassification]({FIGURES[2]})', '']
    lines += _window_table(mis)
    lines += ['', f'Fitted one exponential: decay rate b = {_fmt(fit.decay_rate, ".3e")} per '
              f'step (95 % CI {_fmt(lo, ".3e")} .. {_fmt(hi, ".3e")}), half-life '
              f'{_fmt(fit.half_life, ".0f")} steps; likelihood ratio against a constant rate '
              f'{_fmt(fit.lr_statistic, ".1f")}, p = {_fmt(fit.p_value, ".2e")} assuming Poisson '
              f'counts; deviance {_fmt(fit.deviance, ".1f")} on {fit.deviance_dof} dof. Per seed '
              '(first -> last rate): '
              + ', '.join(f'{a:.4f} -> {b:.4f}' for a, b in mis.per_run) + '.', '',
              '**What the data show.** ' + plain_words(judgement), '']
    if judgement is not None:
        lines += ['In detail: ' + judgement.summary(), '']
    rfit = rep.fit
    same = mis.windows.count == rep.windows.count
    lines += ['## Repartition frequency', '', f'![repartition]({FIGURES[3]})', '']
    if same:
        lines += ['With active consistency checking every misclassification repartitions its '
                  'region at once, so this series is the misclassification series.', '']
    lines += [
              f'Decay rate b = {_fmt(rfit.decay_rate, ".3e")} per step (95 % CI '
              f'{_fmt(rfit.ci95[0], ".3e")} .. {_fmt(rfit.ci95[1], ".3e")}), p = '
              f'{_fmt(rfit.p_value, ".2e")}; first -> last rate {_fmt(rep.first_rate)} -> '
              f'{_fmt(rep.last_rate)}.', '']
    lines += ['## Characteristic regions', '', f'![regions]({FIGURES[4]})', '',
              '| action | regions at the end (mean over seeds) |', '|---|---|']
    lines += [f'| {a} | {v:.1f} |' for a, v in data['regions_final_per_action'].items()]
    lines += [f'| all | {data["regions_final"]:.1f} (after the wander: '
              f'{data["regions_after_wander"]:.1f}) |', '']
    planning = data['planning']
    lines += ['## Planning', '']
    if 'skipped' in planning:
        lines += [f'Offline plan check skipped: {planning["skipped"]}', '']
    if 'initial_simple' in planning:
        lines += ['Offline check: each task is planned with OQBs on a fixed model, from the '
                  'centre of the previous task\'s goal (the first from the world\'s start), and '
                  'each plan step\'s action is executed in the pure simulator until its next '
                  'region is entered. *Simple*: a step that leaves its OQB or stops making '
                  'progress fails the task; *reactive*: a patch plan to the step\'s next region '
                  'replaces it (at most 5). The model stays as the wander left it. *Navigation '
                  'loop*: `ginko_planner.navigation.Navigator`, what the planner node runs '
                  '(plans, reactive monitor, relearning, exploration when stuck), on a copy of '
                  'the memory that learns every step, carried from task to task, run once from '
                  'the learned memory and once from a fresh memory holding only the initial '
                  'model (same tasks, same seed): the like-for-like comparison of the two '
                  'models under GINKO\'s executor. The tasks are the run\'s navigation tasks '
                  'plus ten detours around obstacle A or B. *Action steps per task* counts '
                  'every task (a failed one with the steps it took before it stopped).', '',
                  f'![planning]({FIGURES[5]})', '',
                  '| model | executor | tasks | reached | success | action steps per task | '
                  'action steps (reached) | patch plans | replans | exploration steps |',
                  '|---|---|---|---|---|---|---|---|---|---|']
        for key, model, executor in _PLANNING_ROWS:
            if key not in planning:
                continue
            s = planning[key]
            lines.append(f'| {model} | {executor} | {s["tasks"]} | {s["succeeded"]} | '
                         f'{_pct(s["success_rate"])} | '
                         f'{_fmt(s.get("mean_action_steps"), ".1f")} | '
                         f'{_fmt(s["mean_action_steps_succeeded"], ".1f")} | '
                         f'{s["patch_plans"]} | {s.get("replans", 0)} | '
                         f'{s.get("explore_steps", 0)} |')
        lines += ['']
    if 'live' in planning:
        s = planning['live']
        lines += [f'Live run (`/ginko/navigate`, learning on): {s["succeeded"]} of {s["tasks"]} '
                  f'tasks reached ({_pct(s["success_rate"])}), {s["mean_steps_taken"]:.1f} '
                  f'steps per task, {s["patch_plans"]} patch plans, {s["replans"]} replans.', '']
    elif 'initial_simple' in planning:
        lines += ['No live navigation tasks in the run (no summary.json tasks): the learned '
                  'success rate above is the offline '
                  + ('navigation loop\'s.' if 'learned_navigator' in planning
                     else 'fixed-model check\'s.'), '']
    return '\n'.join(lines) + '\n'


_PLANNING_ROWS = (
    ('initial_navigator', 'initial', 'navigation loop, learning on'),
    ('learned_navigator', 'learned', 'navigation loop, learning on'),
    ('initial_simple', 'initial', 'fixed model, simple monitor'),
    ('initial_reactive', 'initial', 'fixed model, reactive monitor'),
    ('learned_simple', 'learned', 'fixed model, simple monitor'),
    ('learned_reactive', 'learned', 'fixed model, reactive monitor'),
    ('learned_expected_steps', 'learned', 'fixed model, reactive monitor, expected_steps cost'),
)
"""(planning key, model, executor) of the planning table, the navigator's pair first."""


def plain_words(judgement: Optional[DecayJudgement],
                what: str = 'misclassification rate') -> str:
    """The decay in plain words: whether it is significant, whether it is one exponential."""
    if judgement is None:
        return (f'Too few windows or events to judge how the {what} falls (the run is too '
                'short, or there are no misclassifications after the first window).')
    sig = judgement.decays and judgement.p_value_quasi < ACCEPT_P and (
        judgement.p_value_seeds is None or judgement.p_value_seeds < ACCEPT_P)
    one = judgement.shape_p_value >= ACCEPT_P and judgement.best_shape == 'exponential'
    if not judgement.decays:
        head = f'The {what} does not fall over the run.'
    elif not sig:
        head = f'The {what} falls, but not significantly once overdispersion is accounted for.'
    elif one:
        head = f'The {what} falls significantly, and it falls as one exponential.'
    elif judgement.best_shape == 'exponential':
        head = (f'The {what} falls significantly, but one exponential does not fit it well; '
                'no other shape compared fits better.')
    else:
        head = (f'The {what} falls significantly, but not as one exponential: '
                f'{SHAPE_WORDS[judgement.best_shape]} describes the fall best.')
    return head


def _window_table(analysis) -> list[str]:
    w = analysis.windows
    expected = analysis.fit.expected_counts(w)
    lines = ['| window (steps) | events | steps (all seeds) | rate | fitted expected events |',
             '|---|---|---|---|---|']
    for s, e, c, x, r, m in zip(w.start, w.end, w.count, w.exposure, w.rate, expected):
        lines.append(f'| [{s}, {e}) | {c} | {x} | {r:.5f} | {_fmt(float(m), ".1f")} |')
    return lines


def _fmt(v: Optional[float], spec: str = '.4f') -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return 'n/a'
    return format(v, spec)


def _pct(v: Optional[float]) -> str:
    return 'n/a' if v is None else f'{100 * v:.1f} %'
