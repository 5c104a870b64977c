"""What the paper-reproduction studies share: their runs, and intervals over seeds and tasks.

A study trains one model per (variant, seed) on one dataset, evaluates every run on the
same tasks and compares the variants. `train_runs` trains (or resumes) the runs;
`run` does a whole study's work (dataset, runs, one evaluation of them all);
`two_level_ci` and `describe` summarize a metric measured for S seeds on T tasks, so that
an interval holds both the spread between training seeds and that between tasks;
`compare` states a difference and what it says of a claim.
"""

from __future__ import annotations

import pathlib
import time
from typing import Mapping, Sequence

import jax
import ml_collections
import numpy as np

from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.training import trainer

MODELS = {'joint': 0.1, 'inverse': 0.0}   # lambda, the forward term's weight.


def train_runs(config: ml_collections.ConfigDict, workdir: pathlib.Path,
               runs: Mapping[str, Mapping]) -> dict:
  """Trains (or resumes) each run {name: {config field: value}} of `config` in
  WORKDIR/runs/NAME on the dataset WORKDIR/data; returns {name: training summary}."""
  out = {}
  for name, overrides in runs.items():
    run = ml_collections.ConfigDict(config.to_dict())
    run.update_from_flattened_dict(dict(overrides))
    run.train.data_dir = str(workdir / 'data')
    run.eval.after_training.num_episodes = 0
    print(f'study: training {name}', flush=True)
    out[name] = trainer.train_and_evaluate(run, workdir / 'runs' / name)
  return out


def run(config: ml_collections.ConfigDict, workdir: pathlib.Path, runs: Mapping[str, Mapping],
        suites: Sequence[str], planners: Sequence[str], num_episodes: int) -> tuple:
  """The dataset WORKDIR/data (generated unless there), every run of `runs` trained
  (`train_runs`), then the parameters each kept evaluated by `planners` on the same tasks
  of `suites` in one `runner.evaluate_models` call (WORKDIR/eval). Returns ({name:
  training summary}, the evaluation's results, {stage: wall seconds})."""
  if jax.process_count() > 1:
    raise ValueError('a study runs in one process')
  runner.validate(config, suites, planners)
  workdir.mkdir(parents=True, exist_ok=True)
  start = time.perf_counter()
  trainer.validate(config, len(trainer.training_devices(config)))
  trainer.ensure_dataset(config, workdir)
  generated = time.perf_counter()
  summaries = train_runs(config, workdir, runs)
  trained = time.perf_counter()
  models = {n: checkpoints.load_params(config, workdir / 'runs' / n)[0] for n in runs}
  results = runner.evaluate_models(config, models, workdir / 'eval', suites, planners,
                                   num_episodes)
  stages = dict(generate=generated - start, train=trained - generated,
                evaluate=time.perf_counter() - trained)
  return summaries, results, stages


def two_level_ci(values: np.ndarray, samples: int = metrics.BOOTSTRAP_SAMPLES,
                 seed: int = 0) -> tuple[float, float]:
  """Percentile bootstrap 95% interval of the mean of `values` [S seeds, T tasks]: each
  resample draws S seeds with replacement, then T tasks with replacement (the same tasks
  for every drawn seed, as every seed ran the same tasks)."""
  values = np.asarray(values, np.float64)
  s, t = values.shape
  if s * t < 2:
    return float('nan'), float('nan')
  rng = np.random.default_rng(seed)
  seeds = rng.integers(0, s, (samples, s))
  tasks = rng.integers(0, t, (samples, t))
  means = values[seeds[:, :, None], tasks[:, None, :]].mean(axis=(1, 2))
  lo, hi = np.percentile(means, [2.5, 97.5])
  return float(lo), float(hi)


def describe(values: np.ndarray) -> dict:
  """Mean with its `two_level_ci` and the median of `values` [S, T]."""
  values = np.atleast_2d(np.asarray(values, np.float64))
  return dict(mean=float(values.mean()), mean_ci=two_level_ci(values),
              median=float(np.median(values)))


def compare(better: np.ndarray, worse: np.ndarray, claim: str) -> dict:
  """`worse - better` ([S, T] or [T], broadcast to one shape: a baseline's [T] against a
  model's seeds) with its `two_level_ci`, and the claim that `better` is lower:
  'held' (interval above 0), 'did not hold' (below 0) or 'inconclusive' (it holds 0);
  with claim 'parity', 'consistent with parity' where the interval holds 0."""
  better, worse = np.atleast_2d(better), np.atleast_2d(worse)
  diff = np.broadcast_to(worse, np.broadcast_shapes(better.shape, worse.shape)) - better
  lo, hi = two_level_ci(diff)
  if claim == 'parity':
    verdict = ('consistent with parity: the interval includes no difference' if lo <= 0 <= hi
               else 'did not hold: the interval excludes parity')
  elif lo > 0:
    verdict = 'held'
  elif hi < 0:
    verdict = 'did not hold: the other way round'
  else:
    verdict = 'inconclusive: the interval includes no difference'
  return dict(difference=float(diff.mean()), ci=(lo, hi), verdict=verdict)
