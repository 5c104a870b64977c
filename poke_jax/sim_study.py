"""The paper's 2-D study (its Figure 5c): does the forward model regularize the inverse one?

The paper trains the joint model (lambda = 0.1) and the inverse-only model (lambda = 0) on
10K, 20K and 100K pokes of a rectangle on a plane and finds the joint model closer to the
goal, in fewer pokes, at 10K and 20K, and the two at par at 100K. `run` measures that
claim in the plane world (`sim.world='plane'`, the `sim2d` and `sim2d_cpu` variants):

1. one dataset in WORKDIR/data (generated from the config unless it is there); every
   training set is the first N pairs of its train split (`train.num_examples`), so the
   smaller sets are nested in the larger and all runs validate on the same split;
2. for each size N, model and seed, a run in WORKDIR/runs/{model}_{N}_s{seed} (resumed or
   skipped where it is there), `train.num_steps` steps, the parameters of its lowest
   validation loss kept (`train.best_metric`);
3. every run's greedy planner, and the baselines once, on the same tasks of one suite
   (`eval.seed`, `num_episodes` of them), in one `runner.evaluate_models` call;
4. WORKDIR/study.json (every run's validation figures, every episode's distance to the
   goal before each poke and at the end), WORKDIR/study.md (the tables and the verdict on
   the claim, on the final distance and on the failure rate) and
   WORKDIR/distance_to_goal.png (the figure: mean distance against pokes).

Intervals are percentile bootstrap 95% intervals over seeds and tasks
(`studies.two_level_ci`: seeds resampled, then tasks, both with replacement), so that they
hold both the spread between training seeds and that between tasks.
"""

from __future__ import annotations

import json
import pathlib
from typing import Sequence

import ml_collections
import numpy as np

from poke_jax import studies
from poke_jax import viz
from poke_jax.evaluation import runner
from poke_jax.sim import scene

BASELINES = ('blob', 'random', 'oracle')
SUMMARY_FILE = 'study.json'
MODELS = studies.MODELS


def run_name(model: str, size: int, seed: int) -> str:
  return f'{model}_{size}_s{seed}'


def verdict(joint: np.ndarray, inverse: np.ndarray, size: int,
            small_sizes: Sequence[int]) -> dict:
  """The paper's claim at `size` from the joint and inverse final distances [S, T]: the
  joint model closer at `small_sizes`, the two at par at the others (`studies.compare`)."""
  return studies.compare(joint, inverse, 'lower' if size in small_sizes else 'parity')


def _check(config, sizes: Sequence[int], seeds: Sequence[int]) -> None:
  if scene.world_kind(config.sim) != 'plane':
    raise ValueError(f"the 2-D study runs in the plane world: sim.world={config.sim.world!r} "
                     f"(use --config=poke_jax/configs/default.py:sim2d or :sim2d_cpu)")
  if not sizes or min(sizes) <= 0:
    raise ValueError(f'training set sizes {list(sizes)} must be positive')
  if not seeds:
    raise ValueError('the study needs at least one seed')
  d = config.data
  train_pairs = d.num_pokes * (1 - d.validation_fraction - d.test_fraction)
  if max(sizes) > train_pairs:
    raise ValueError(f'the largest training set ({max(sizes)} pairs) exceeds the train '
                     f'split of data.num_pokes={d.num_pokes} (about {int(train_pairs)} pairs)')


def runs(sizes: Sequence[int], seeds: Sequence[int]) -> dict:
  """{run name: config overrides} of every model, size and seed (`studies.run`'s runs)."""
  return {run_name(model, size, seed): {'seed': seed, 'model.fwd_weight': fwd_weight,
                                        'train.num_examples': size}
          for size in sizes for model, fwd_weight in MODELS.items() for seed in seeds}


def summarize(results: dict, suite: str, sizes: Sequence[int], seeds: Sequence[int],
              baselines: Sequence[str], small_sizes: Sequence[int]) -> dict:
  """Per (model, size): final distance (cm) and relative location error over seeds and
  tasks, the share of episodes ending within `eval.success_distance` (success), the mean
  distance curve; per size: inverse minus joint and the verdict, on the final distance
  and on the failure rate (the heavy tail of the distances is their failures); the
  baselines' figures."""
  by = results[suite]
  episodes = lambda label: by[label]['episodes']
  table, curves, comparisons = [], {}, []
  for size in sizes:
    finals, failures = {}, {}
    for model in MODELS:
      labels = [runner.label('greedy', run_name(model, size, s)) for s in seeds]
      curve = np.array([episodes(l)['distance_curve'] for l in labels]) * 100  # [S, T, K+1]
      final = curve[..., -1]
      rel = np.array([episodes(l)['relative_location_error'] for l in labels])
      stopped = np.array([episodes(l)['stopped'] for l in labels])
      success = np.array([episodes(l)['success_rate'] for l in labels])
      finals[model], failures[model] = final, 1 - success
      curves[f'{model} {size}'] = curve.mean(axis=(0, 1)).tolist()
      table.append(dict(model=model, size=size, final_distance_cm=studies.describe(final),
                        relative_location_error=studies.describe(rel),
                        per_seed_final_cm=final.mean(1).tolist(),
                        stopped=float(stopped.mean()), success=float(success.mean())))
    c = verdict(finals['joint'], finals['inverse'], size, small_sizes)
    f = verdict(failures['joint'], failures['inverse'], size, small_sizes)
    comparisons.append(dict(size=size, inverse_minus_joint_cm=c['difference'], ci=c['ci'],
                            verdict=c['verdict'], inverse_minus_joint_failures=f['difference'],
                            failures_ci=f['ci'], failures_verdict=f['verdict']))
  base = {}
  for name in baselines:
    e = episodes(name)
    curve = np.array(e['distance_curve']) * 100                            # [T, K+1]
    base[name] = dict(final_distance_cm=studies.describe(curve[None, :, -1]),
                      success=float(np.mean(e['success_rate'])),
                      relative_location_error=studies.describe(e['relative_location_error']),
                      curve=curve.mean(0).tolist())
  return dict(table=table, comparisons=comparisons, curves=curves, baselines=base)


def figure(summary: dict, sizes: Sequence[int], suite: str) -> np.ndarray:
  """Mean distance to the goal (cm) against pokes: one panel per training set size, the
  joint and inverse models (means over seeds and tasks) and the baselines."""
  panels = []
  for size in sizes:
    series = {}
    for model in MODELS:
      curve = summary['curves'][f'{model} {size}']
      series[model] = (range(len(curve)), curve)
    for name, b in summary['baselines'].items():
      series[name] = (range(len(b['curve'])), b['curve'])
    panels.append(viz.line_chart(
        series, f'{suite}: distance to goal (cm) against pokes, {size} training pairs'))
  return np.concatenate(panels, 0)


def markdown(report: dict) -> str:
  s = report['summary']
  fmt = lambda d: f'{d["mean"]:.2f} [{d["mean_ci"][0]:.2f}, {d["mean_ci"][1]:.2f}], {d["median"]:.2f}'
  lines = ['# The 2-D study: joint against inverse-only by training set size', '',
           f'Workdir `{report["workdir"]}`, config variant `{report["variant"]}`, suite '
           f'`{report["suite"]}` ({report["num_episodes"]} tasks, the same for every run), '
           f'seeds {report["seeds"]}; wall {report["total_s"]:.0f} s.', '',
           'Final distance to the goal (cm) and relative location error of greedy planning: '
           'mean [95% interval over seeds and tasks], median; success: the share of '
           'episodes ending within `eval.success_distance`.', '',
           '| model | training pairs | final distance (cm) | relative location error | '
           'success | stopped | per-seed mean (cm) |',
           '| --- | ---: | ---: | ---: | ---: | ---: | --- |']
  for row in s['table']:
    lines.append(f'| {row["model"]} | {row["size"]} | {fmt(row["final_distance_cm"])} | '
                 f'{fmt(row["relative_location_error"])} | {row["success"]:.2f} | '
                 f'{row["stopped"]:.2f} | '
                 + ', '.join(f'{v:.2f}' for v in row['per_seed_final_cm']) + ' |')
  for name, b in s['baselines'].items():
    lines.append(f'| {name} | | {fmt(b["final_distance_cm"])} | '
                 f'{fmt(b["relative_location_error"])} | {b["success"]:.2f} | | |')
  lines += ['', '| training pairs | inverse minus joint (cm) | 95% interval | the claim | '
            'inverse minus joint, failure rate | 95% interval | the claim on failures |',
            '| ---: | ---: | --- | --- | ---: | --- | --- |']
  for c in s['comparisons']:
    lines.append(f'| {c["size"]} | {c["inverse_minus_joint_cm"]:.2f} | '
                 f'[{c["ci"][0]:.2f}, {c["ci"][1]:.2f}] | {c["verdict"]} | '
                 f'{c["inverse_minus_joint_failures"]:+.3f} | [{c["failures_ci"][0]:+.3f}, '
                 f'{c["failures_ci"][1]:+.3f}] | {c["failures_verdict"]} |')
  lines += ['', '| run | location top-1 | angle top-1 | length top-1 | validation loss |',
            '| --- | ---: | ---: | ---: | ---: |']
  for name, v in report['validation'].items():
    lines.append(f'| {name} | {v["location_acc"]:.3f} | {v["angle_acc"]:.3f} | '
                 f'{v["length_acc"]:.3f} | {v["loss"]:.3f} |')
  return '\n'.join(lines) + '\n'


def run(config: ml_collections.ConfigDict, workdir: str | pathlib.Path,
        sizes: Sequence[int] = (10_000, 20_000, 100_000), seeds: Sequence[int] = (0, 1, 2),
        num_episodes: int | None = None, suite: str | None = None,
        baselines: Sequence[str] = BASELINES, small_sizes: Sequence[int] = (10_000, 20_000),
        variant: str = '') -> dict:
  """The whole study in `workdir`; returns the report it writes (study.json, study.md,
  distance_to_goal.png). `small_sizes` are those at which the paper finds the joint model
  ahead (at the others, at par); `suite` defaults to the first of `eval.suites`."""
  sizes, seeds = tuple(int(n) for n in sizes), tuple(int(s) for s in seeds)
  _check(config, sizes, seeds)
  suite = suite or runner.names(config.eval.suites)[0]
  num = config.eval.num_episodes if num_episodes is None else num_episodes
  workdir = pathlib.Path(workdir)
  summaries, results, stages = studies.run(config, workdir, runs(sizes, seeds), [suite],
                                           ('greedy',) + tuple(baselines), num)
  summary = summarize(results, suite, sizes, seeds, baselines, small_sizes)
  report = dict(workdir=str(workdir), variant=variant, suite=suite, num_episodes=num,
                sizes=list(sizes), seeds=list(seeds), small_sizes=list(small_sizes),
                stages_s=stages, total_s=sum(stages.values()), summary=summary,
                validation={k: v['validation'] for k, v in summaries.items()})
  (workdir / SUMMARY_FILE).write_text(json.dumps(report, indent=2, default=float))
  (workdir / 'study.md').write_text(markdown(report))
  viz.write_png(workdir / 'distance_to_goal.png', figure(summary, sizes, suite))
  return report
