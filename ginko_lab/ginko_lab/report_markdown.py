"""report.md: the verdicts first, then the method, the figures and the tables."""
from __future__ import annotations

import math
from typing import Optional, Sequence

from ginko_lab.acceptance import NOISE_TOLERANCE
from ginko_lab.figures import FIGURES
from ginko_lab.runs import Run

__all__ = ['render_markdown']


def render_markdown(data: dict, mis, rep, runs: Sequence[Run], world) -> str:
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
        if entry.get('applies') is False:
            return ('PASS' if entry.get('pass') else 'not met') + ' (asked of the exact world)'
        return 'PASS' if entry.get('pass') else 'FAIL'

    fit = mis.fit
    lo, hi = fit.ci95
    lines += ['## Acceptance', '', '| criterion | measured | verdict |', '|---|---|---|']
    fall = data['misclassification_fall']
    times = 'inf' if fall is None and mis.last_rate == 0 else _fmt(fall, '.1f')
    lines.append(
        f'| misclassification rate falls >= 10x from the first {data["first_window_steps"]} '
        f'to the last {data["last_window_steps"]} steps (pooled) | {_fmt(mis.first_rate)} -> '
        f'{_fmt(mis.last_rate)} ({times}x) | {verdict("rate_falls_10x")} |')
    lines.append(
        f'| fitted decay rate b > 0 with p < 0.01 against a constant rate | b = '
        f'{_fmt(fit.decay_rate, ".3e")}/step (95 % CI {_fmt(lo, ".3e")} .. {_fmt(hi, ".3e")}), '
        f'p = {_fmt(fit.p_value, ".2e")} | {verdict("decay_positive_p_below_0.01")} |')
    lines.append(f'| the region count grows | {data["regions_initial"]:.0f} -> '
                 f'{data["regions_final"]:.1f} (mean over seeds) | {verdict("regions_grow")} |')
    if 'nav_learned_at_least_95' in acc:
        src = {'live': 'live run', 'navigator': 'offline, navigation loop learning on',
               'offline': 'offline, fixed model'}[data['nav_success_learned_source']]
        lines.append(f'| after learning, >= 95 % of the navigation tasks succeed ({src}) | '
                     f'{_pct(data["nav_success_learned"])} | '
                     f'{verdict("nav_learned_at_least_95")} |')
    if 'nav_initial_fails_most' in acc:
        lines.append(f'| with the initial model most tasks fail (offline check) | '
                     f'{_pct(data["nav_success_initial"])} succeed | '
                     f'{verdict("nav_initial_fails_most")} |')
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
              'counts.)', '']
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
    shape = ('the windows agree with an exponential shape'
             if fit.deviance_p_value >= 0.01 else
             'the exponential *shape* is rejected (the fall is faster early and slower late '
             'than one exponential): read b as the average decay over the run')
    lines += ['', f'Decay rate b = {_fmt(fit.decay_rate, ".3e")} per step (95 % CI '
              f'{_fmt(lo, ".3e")} .. {_fmt(hi, ".3e")}), half-life '
              f'{_fmt(fit.half_life, ".0f")} steps; likelihood ratio against a constant rate '
              f'{_fmt(fit.lr_statistic, ".1f")}, p = {_fmt(fit.p_value, ".2e")}. Goodness of '
              f'fit: deviance {_fmt(fit.deviance, ".1f")} on {fit.deviance_dof} dof, p = '
              f'{_fmt(fit.deviance_p_value, ".2e")}: {shape}. Per seed (first -> last rate): '
              + ', '.join(f'{a:.4f} -> {b:.4f}' for a, b in mis.per_run) + '.', '']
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
                  'the learned memory that learns every step, carried from task to task. The '
                  'tasks are the run\'s navigation tasks plus ten detours around obstacle A or '
                  'B.', '',
                  f'![planning]({FIGURES[5]})', '',
                  '| model, monitor, cost | tasks | reached | success | plan steps | expected '
                  'action steps | action steps (reached) | patch plans |',
                  '|---|---|---|---|---|---|---|---|']
        for key, name in (('initial_simple', 'initial, simple, steps'),
                          ('initial_reactive', 'initial, reactive, steps'),
                          ('learned_simple', 'learned, simple, steps'),
                          ('learned_reactive', 'learned, reactive, steps'),
                          ('learned_expected_steps', 'learned, reactive, expected_steps'),
                          ('learned_navigator', 'learned, navigation loop learning on, '
                                                'steps')):
            if key not in planning:
                continue
            s = planning[key]
            lines.append(f'| {name} | {s["tasks"]} | {s["succeeded"]} | '
                         f'{_pct(s["success_rate"])} | {_fmt(s["mean_plan_steps"], ".1f")} | '
                         f'{_fmt(s["mean_expected_steps"], ".1f")} | '
                         f'{_fmt(s["mean_action_steps_succeeded"], ".1f")} | '
                         f'{s["patch_plans"]} |')
        lines += ['']
    if 'live' in planning:
        s = planning['live']
        lines += [f'Live run (`/ginko/navigate`, learning on): {s["succeeded"]} of {s["tasks"]} '
                  f'tasks reached ({_pct(s["success_rate"])}), {s["mean_steps_taken"]:.1f} '
                  f'steps per task, {s["patch_plans"]} patch plans, {s["replans"]} replans.', '']
    elif 'initial_simple' in planning:
        lines += ['No live navigation tasks in the run (no summary.json tasks): the learned '
                  'success rate above is the offline check.', '']
    return '\n'.join(lines) + '\n'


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
