"""The whole experiment in one call: generate -> train -> evaluate, each stage timed.

`run(config, workdir)` makes the dataset (unless WORKDIR/data, or `train.data_dir`,
already holds it), trains until `train.num_steps` (resuming a run that stopped), loads
the parameters training kept for their validation loss and evaluates them in closed loop
on the config's `eval` section (suites, planners, tasks a suite). It writes
WORKDIR/eval/ (as `poke_jax.experiments.evaluate` does) and one summary,
WORKDIR/pipeline.json and a short WORKDIR/pipeline.md: the wall seconds of each stage,
the validation accuracies against chance, and the evaluation's table. On an accelerator
(`eval.compile_early`) the evaluation's programs compile in a thread while it trains.
The train entry
point's short evaluation after training (`eval.after_training`) is `closed_loop` too.
"""

from __future__ import annotations

from concurrent import futures
import json
import pathlib
import time
from typing import Sequence

import jax
import ml_collections

from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.planning import planners
from poke_jax.training import trainer

STAGES = ('generate', 'train', 'evaluate')
SUMMARY_FILE = 'pipeline.json'


def closed_loop(config: ml_collections.ConfigDict, workdir: pathlib.Path, out: pathlib.Path,
                suites: Sequence[str], planners: Sequence[str], num_episodes: int) -> dict:
  """Evaluates the parameters of the run in `workdir` (`checkpoints.load_params`: the
  best ones) on `suites` with `planners`; writes OUT/metrics.json and pictures."""
  params, _ = checkpoints.load_params(config, workdir)
  return runner.evaluate(config, params, out, suites, planners, num_episodes)


def table_rows(results: dict, metric_names: Sequence[str] = metrics.METRICS) -> list[dict]:
  """One row per (suite, planner): each metric's mean, its 95% interval and median."""
  return [dict(suite=suite, planner=planner,
               **{m: dict(mean=r[m]['mean'], mean_ci=list(r[m]['mean_ci']), median=r[m]['median'])
                  for m in metric_names}, num_episodes=r['num_episodes'],
               stopped_when_solved=r['stopped_when_solved'])
          for suite, by_planner in results.items() for planner, r in by_planner.items()]


def markdown(report: dict) -> str:
  """The summary as markdown: stage times, validation accuracies, evaluation table."""
  lines = ['# Pipeline summary', '', f'Workdir `{report["workdir"]}`, config variant '
           f'`{report["variant"]}`.', '', '| stage | wall s |', '| --- | ---: |']
  lines += [f'| {s} | {report["stages_s"][s]:.1f} |' for s in STAGES]
  lines += [f'| total | {report["total_s"]:.1f} |', '']
  val, chance = report['train'].get('validation', {}), report['train'].get('chance', {})
  if val:
    lines += ['| validation | top-1 | chance |', '| --- | ---: | ---: |']
    lines += [f'| {k} | {val[k]:.3f} | {chance.get(k, float("nan")):.3f} |'
              for k in ('location_acc', 'angle_acc', 'length_acc') if k in val]
    lines.append('')
  names = ('relative_location_error', 'pose_error_deg', 'success_rate', 'num_pokes')
  lines += ['| suite | planner | tasks | ' + ' | '.join(f'{n}: mean [95% CI], median'
                                                      for n in names) + ' |',
            '| --- | --- | ---: |' + ' ---: |' * len(names)]
  for row in report['evaluation']:
    cells = ' | '.join(f'{row[n]["mean"]:.3f} [{row[n]["mean_ci"][0]:.3f}, '
                       f'{row[n]["mean_ci"][1]:.3f}], {row[n]["median"]:.3f}' for n in names)
    lines.append(f'| {row["suite"]} | {row["planner"]} | {row["num_episodes"]} | {cells} |')
  return '\n'.join(lines) + '\n'


def run(config: ml_collections.ConfigDict, workdir: str | pathlib.Path,
        variant: str = '') -> dict:
  """generate -> train -> evaluate in `workdir`; returns the summary it writes
  (WORKDIR/pipeline.json, pipeline.md). `variant` names the config in the summary."""
  if jax.process_count() > 1:
    raise ValueError('the pipeline runs in one process: on several hosts, train with '
                     'poke_jax.experiments.train --distributed, then evaluate on one')
  workdir = pathlib.Path(workdir)
  stages, start = {}, time.perf_counter()
  clock = start
  def lap(stage):
    nonlocal clock
    now = time.perf_counter()
    stages[stage], clock = now - clock, now
    print(f'pipeline: {stage} took {stages[stage]:.1f} s', flush=True)

  trainer.validate(config, len(trainer.training_devices(config)))  # Before any data.
  workdir.mkdir(parents=True, exist_ok=True)
  trainer.ensure_dataset(config, workdir)
  lap('generate')
  e = config.eval
  early = None
  if runner.compiles_early(config):
    # The evaluation's programs compile on the host's cores while the training runs on the
    # accelerator (`runner.compile_episodes`); the evaluation then starts at once.
    early = futures.ThreadPoolExecutor(1, thread_name_prefix='compile_episodes').submit(
        runner.compile_episodes, config, planners.dummy_params(config), e.suites, e.planners,
        e.num_episodes)
  summary = trainer.train_and_evaluate(config, workdir)
  lap('train')
  compiled_s = None
  if early is not None:
    try:
      compiled_s = early.result()
      print(f'pipeline: the evaluation\'s programs compiled in {compiled_s:.1f} s beside '
            f'the training', flush=True)
    except Exception as error:  # pylint: disable=broad-except
      print(f'pipeline: compiling the evaluation beside the training failed ({error!r}); '
            f'the evaluation compiles its programs itself', flush=True)
  results = closed_loop(config, workdir, workdir / 'eval', e.suites, e.planners, e.num_episodes)
  lap('evaluate')
  report = dict(workdir=str(workdir), variant=variant, stages_s=stages,
                total_s=time.perf_counter() - start, train=summary,
                evaluation=table_rows(results), evaluation_compiled_early_s=compiled_s)
  (workdir / SUMMARY_FILE).write_text(json.dumps(report, indent=2, default=float))
  (workdir / 'pipeline.md').write_text(markdown(report))
  return report
