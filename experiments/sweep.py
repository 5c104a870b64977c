"""Trains several variants of one config on one dataset and prints their validation figures.

  python experiments/sweep.py --data_dir DIR/data --out OUT \
      [--variant default] [--seeds 0] RUN...

Each RUN is `name` or `name:field=value,field=value` (config overrides, values parsed as
Python literals where they can be); each trains in OUT/name[_sSEED] from scratch (or
resumes there) and prints one line: name, seed, validation location / angle / length top-1
and loss, training samples and seconds. Used for the regularization and architecture
choices of the default model (issue 4), on the device machine where a run takes seconds.
"""

import argparse
import ast
import json
import pathlib
import time

from poke_jax.configs import default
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
  args = parser.parse_args()
  out = pathlib.Path(args.out)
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
      summary = trainer.train_and_evaluate(config, out / f'{name}_s{seed}')
      v = summary['validation']
      print(json.dumps(dict(
          name=name, seed=seed, location_acc=round(v['location_acc'], 4),
          angle_acc=round(v['angle_acc'], 4), length_acc=round(v['length_acc'], 4),
          loss=round(v['loss'], 4),
          samples=config.train.num_steps * config.train.batch_size,
          seconds=round(time.perf_counter() - start, 1))), flush=True)


if __name__ == '__main__':
  main()
