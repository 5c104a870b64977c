"""The paper's arena findings (its Figure 5a and 5b), measured with seeds and intervals.

(a) `single`, nearby goals and one poke, scored by pose error: the paper finds both the
    inverse and the joint model more accurate than the blob baseline; the start's pose
    error stands beside them (`NO_POKE`: what not poking scores on the same tasks); on
    `poked`, the same protocol with goals a poke reached (`planning/tasks.py`), likewise;
(b) `far`, goals several training pokes away, scored by relative location error: the
    paper finds the joint model ahead of the inverse model and about level with blob.
The project's own columns: `forward_search` (planning with the forward model) beside
greedy, and the `obstacle` suite, where the paper expects greedy planning to fail and
proposes forward-model planning as the remedy.

`run` trains the joint (lambda 0.1) and inverse-only (lambda 0) models for every seed on
one dataset (WORKDIR/runs/{model}_s{seed}), evaluates every run and the baselines on the
same tasks (`runner.evaluate_models`) and writes the report; `report` builds it from any
evaluation results whose labels are `PLANNER@{model}_s{seed}` (an `evaluate --workdirs`
of runs so named, on another machine, gives the same figures). Intervals are
`studies.two_level_ci` (seeds, then tasks, resampled); a baseline that uses no model has
one value per task, compared with each seed's.
"""

from __future__ import annotations

import json
import pathlib
from typing import Sequence

import ml_collections
import numpy as np

from poke_jax import studies
from poke_jax import viz
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner

SUITES = ('single', 'far', 'obstacle')
PLANNERS = ('greedy', 'forward_search')
BASELINES = ('blob',)
# Per suite: its figure's name, the metric and what the paper says of it.
FIGURES = {
    'single': ('fig5a', 'pose_error_deg', 'pose error after one poke (deg)'),
    'poked': ('fig5a_poked', 'pose_error_deg',
              'pose error after one poke, goals a poke reached (deg)'),
    'far': ('fig5b', 'relative_location_error', 'relative location error, far goals'),
    'obstacle': ('obstacle', 'relative_location_error',
                 'relative location error, an obstacle on the way'),
}
SUMMARY_FILE = 'paper_figures.json'
NO_POKE = 'no poke'   # Figure 5a's reference column: the start's pose error.


def run_name(model: str, seed: int) -> str:
  return f'{model}_s{seed}'


def _values(by_planner: dict, label: str, metric: str) -> np.ndarray | None:
  r = by_planner.get(label)
  return None if r is None else np.asarray(r['episodes'][metric], np.float64)


def columns(by_planner: dict, metric: str, seeds: Sequence[int], planners: Sequence[str],
            baselines: Sequence[str]) -> dict:
  """{column: values}: [S, T] for each (planner, model) evaluated for every seed, [1, T]
  for each baseline evaluated, and for pose error `NO_POKE` [1, T], the start's (every
  planner's episodes hold it, as the tasks are the same); columns without results are
  left out."""
  out = {}
  if metric == 'pose_error_deg':
    start = [r['episodes']['initial_pose_error_deg'] for r in by_planner.values()
             if 'initial_pose_error_deg' in r.get('episodes', {})]
    if start:
      out[NO_POKE] = np.asarray(start[0], np.float64)[None]
  for name in baselines:
    v = _values(by_planner, name, metric)
    if v is not None:
      out[name] = v[None]
  for planner in planners:
    for model in studies.MODELS:
      rows = [_values(by_planner, runner.label(planner, run_name(model, s)), metric)
              for s in seeds]
      if all(r is not None for r in rows):
        out[f'{planner} {model}'] = np.stack(rows)
  return out


def claims(suite: str, cols: dict) -> list[dict]:
  """The paper's claims (and the project's: forward search against greedy, and on the
  pose suites a poke against none and the joint model against the inverse one) that
  `cols` can test."""
  out = []
  def add(text, better, worse, kind):
    if better in cols and worse in cols:
      out.append(dict(claim=text, better=better, worse=worse,
                      **studies.compare(cols[better], cols[worse], kind)))
  if suite in metrics.POSE_SUITES:
    for model in studies.MODELS:
      add(f'the {model} model turns objects more accurately than blob (paper: yes)',
          f'greedy {model}', 'blob', 'lower')
    for model in studies.MODELS:
      add(f'the {model} model\'s poke ends nearer the goal\'s heading than no poke',
          f'greedy {model}', NO_POKE, 'lower')
    add('the joint model turns objects more accurately than the inverse model (the paper '
        'shows both, and states no order)', 'greedy joint', 'greedy inverse', 'lower')
  elif suite == 'far':
    add('the joint model ends closer than the inverse model (paper: yes)',
        'greedy joint', 'greedy inverse', 'lower')
    add('the joint model is about level with blob (paper: yes)', 'greedy joint', 'blob',
        'parity')
  for model in studies.MODELS:
    add(f'forward search beats greedy with the {model} model (the paper\'s proposed remedy)',
        f'forward_search {model}', f'greedy {model}', 'lower')
  return out


def report(results: dict, seeds: Sequence[int], planners: Sequence[str] = PLANNERS,
           baselines: Sequence[str] = BASELINES) -> dict:
  """Per suite of `results` that `FIGURES` names: every column's mean [interval] and
  median, the claims they test, and the runs whose physics diverged on some episodes
  ({label: episodes}, `episodes.run` undoes such a poke and ends the episode)."""
  out = {}
  for suite, (figure, metric, title) in FIGURES.items():
    if suite not in results:
      continue
    cols = columns(results[suite], metric, seeds, planners, baselines)
    out[suite] = dict(figure=figure, metric=metric, title=title,
                      columns={k: dict(tasks=int(v.shape[1]), seeds=int(v.shape[0]),
                                       **studies.describe(v)) for k, v in cols.items()},
                      claims=claims(suite, cols),
                      diverged={k: int(r.get('diverged', 0))
                                for k, r in results[suite].items() if r.get('diverged', 0)})
  return out


def markdown(rep: dict, header: Sequence[str] = ()) -> str:
  lines = ['# The arena findings: Figure 5a and 5b, with seeds', '', *header]
  for suite, r in rep.items():
    lines += ['', f'## `{suite}`: {r["title"]}', '', f'![{r["title"]}]({r["figure"]}.png)', '',
              '| planner | seeds x tasks | mean [95% interval] | median |',
              '| --- | ---: | ---: | ---: |']
    for name, c in r['columns'].items():
      lines.append(f'| {name} | {c["seeds"]} x {c["tasks"]} | {c["mean"]:.3f} '
                   f'[{c["mean_ci"][0]:.3f}, {c["mean_ci"][1]:.3f}] | {c["median"]:.3f} |')
    if r['claims']:
      lines += ['', '| claim | difference (worse - better) | 95% interval | verdict |',
                '| --- | ---: | ---: | --- |']
      for c in r['claims']:
        lines.append(f'| {c["claim"]} | {c["difference"]:.3f} | [{c["ci"][0]:.3f}, '
                     f'{c["ci"][1]:.3f}] | {c["verdict"]} |')
    if r.get('diverged'):
      runs = ', '.join(f'{k} on {n}' for k, n in r['diverged'].items())
      lines += ['', f'The physics diverged (a non-finite or runaway state; the poke undone '
                    f'and its episode ended there) for {runs} of the tasks.']
  return '\n'.join(lines) + '\n'


def write(out_dir: pathlib.Path, rep: dict, header: Sequence[str] = (), **extra) -> None:
  """OUT/paper_figures.json, paper_figures.md and one bar chart per suite."""
  out_dir.mkdir(parents=True, exist_ok=True)
  (out_dir / SUMMARY_FILE).write_text(json.dumps(dict(report=rep, **extra), indent=2,
                                                 default=float))
  (out_dir / 'paper_figures.md').write_text(markdown(rep, header))
  for suite, r in rep.items():
    chart = {suite: {name: {r['metric']: c} for name, c in r['columns'].items()}}
    viz.write_png(out_dir / f'{r["figure"]}.png',
                  figures.bar_chart(chart, r['metric'], f'{suite}: {r["title"]}'))


def load_results(paths: Sequence[str | pathlib.Path]) -> dict:
  """Evaluation results merged from metrics.json files, gzipped or not
  ({suite: {label: summary}})."""
  merged: dict = {}
  for path in paths:
    for suite, by_planner in metrics.read_results(path).items():
      merged.setdefault(suite, {}).update(by_planner)
  return merged


def run(config: ml_collections.ConfigDict, workdir: str | pathlib.Path,
        seeds: Sequence[int] = (0, 1, 2), suites: Sequence[str] = SUITES,
        planners: Sequence[str] = PLANNERS, baselines: Sequence[str] = BASELINES,
        num_episodes: int | None = None, variant: str = '') -> dict:
  """Trains, evaluates and reports in `workdir`; returns what it writes."""
  seeds = tuple(int(s) for s in seeds)
  if not seeds:
    raise ValueError('the arena comparisons need at least one seed')
  num = config.eval.num_episodes if num_episodes is None else num_episodes
  workdir = pathlib.Path(workdir)
  names = {run_name(m, s): {'seed': s, 'model.fwd_weight': w}
           for m, w in studies.MODELS.items() for s in seeds}
  summaries, results, stages = studies.run(config, workdir, names, suites,
                                           tuple(planners) + tuple(baselines), num)
  rep = report(results, seeds, planners, baselines)
  total = sum(stages.values())
  header = [f'Workdir `{workdir}`, config variant `{variant}`, seeds {list(seeds)}, '
            f'{num} tasks a suite (the same for every planner), wall '
            f'{total:.0f} s (generate {stages["generate"]:.0f}, train '
            f'{stages["train"]:.0f}, evaluate {stages["evaluate"]:.0f}).']
  write(workdir, rep, header, variant=variant, seeds=list(seeds), num_episodes=num,
        stages_s=stages, validation={k: v['validation'] for k, v in summaries.items()})
  return rep
