"""Trains several variants of one config on one dataset and prints their figures.

  python experiments/sweep.py --data_dir DIR/data --out OUT \
      [--variant default] [--seeds 0] [--evaluate near,far --episodes 64 \
      --planners greedy --baselines blob] RUN...

Each RUN is `name` or `name:field=value,field=value` (config overrides, values parsed as
Python literals where they can be); each trains in OUT/name_sSEED from scratch (or
resumes there) and prints one JSON line: name, seed, validation location / angle / length
top-1 and loss, training samples and seconds, and with --evaluate the closed-loop figures
of --planners on those suites (the same tasks for every run; compiled programs are shared
by runs of one architecture), written in full to OUT/name_sSEED/eval. The --baselines
(planners that use no model) run once, on the first run's config, and print their own
line. Used for the training and architecture choices of the default model, on a GPU
where a run takes seconds.
"""

import argparse
import ast
import json
import pathlib
import time

from poke_jax.configs import default
from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import runner
from poke_jax.training import trainer


def parse_run(spec: str) -> tuple[str, dict]:
  name, _, fields = spec.partition(':')
  overrides = {}
  for item in filter(None, fields.split(',')):
    key, eq, value = item.partition('=')
    if not eq:
      raise SystemExit(f'run {spec!r}: override {item!r} is not field=value')
    try:
      overrides[key] = ast.literal_eval(value)
    except (ValueError, SyntaxError):
      overrides[key] = value
  return name, overrides


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('runs', nargs='+')
  parser.add_argument('--data_dir', required=True)
  parser.add_argument('--out', required=True)
  parser.add_argument('--variant', default='default')
  parser.add_argument('--seeds', default='0')
  parser.add_argument('--evaluate', default='', help='Suites of a closed-loop evaluation.')
  parser.add_argument('--episodes', type=int, default=64)
  parser.add_argument('--planners', default='greedy')
  parser.add_argument('--baselines', default='')
  args = parser.parse_args()
  out = pathlib.Path(args.out)
  baselines = args.baselines if args.evaluate else ''
  for spec in args.runs:
    name, overrides = parse_run(spec)
    for seed in map(int, args.seeds.split(',')):
      config = default.get_config(args.variant)
      config.seed = seed
      config.train.data_dir = args.data_dir
      config.eval.after_training.num_episodes = 0
      try:
        config.update_from_flattened_dict(overrides)
      except KeyError as e:
        raise SystemExit(f'run {spec!r}: {str(e.args[0]).split(" and cannot")[0]}')
      start = time.perf_counter()
      workdir = out / f'{name}_s{seed}'
      summary = trainer.train_and_evaluate(config, workdir)
      v = summary['validation']
      row = dict(name=name, seed=seed, **{k: round(v[k], 4) for k in sorted(v)},
                 samples=config.train.num_steps * config.train.batch_size,
                 seconds=round(time.perf_counter() - start, 1))
      if args.evaluate:
        params, _ = checkpoints.load_params(config, workdir)
        if baselines:
          print(json.dumps(dict(name=baselines, **closed_loop(
              config, params, out / 'baselines', args.evaluate, baselines, args.episodes))),
                flush=True)
          baselines = ''
        row.update(closed_loop(config, params, workdir / 'eval', args.evaluate,
                               args.planners, args.episodes))
      print(json.dumps(row), flush=True)


def closed_loop(config, params, out_dir, suites, planners, episodes) -> dict:
  """{suite/planner: mean and median relative location error, success and stop rates}."""
  results = runner.evaluate(config, params, out_dir, suites, planners, episodes, verbose=False)
  row = {}
  for suite, by_planner in results.items():
    for planner, r in by_planner.items():
      rel = r['relative_location_error']
      row[f'{suite}/{planner}'] = dict(
          mean=round(rel['mean'], 3), mean_ci=[round(x, 3) for x in rel['mean_ci']],
          median=round(rel['median'], 3), success=round(r['success_rate']['mean'], 3),
          stopped=round(r['stopped']['mean'], 3), pokes=round(r['num_pokes']['mean'], 2),
          pose=round(r['pose_error_deg']['mean'], 1),
          stopped_when_solved=round(r['stopped_when_solved']['rate'], 3))
  return row


if __name__ == '__main__':
  main()
