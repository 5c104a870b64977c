"""Closed-loop evaluation of a trained model (or several) on the task suites.

  python -m poke_jax.experiments.evaluate --workdir DIR \
      [--config.eval.suites=near,far] [--config.eval.planners=greedy,blob] \
      [--config.eval.num_episodes=64] [--out OUT]
  python -m poke_jax.experiments.evaluate --workdirs DIR1,DIR2,... --out OUT [...]

Loads DIR/config.json and the parameters training kept for the lowest validation loss
(DIR/best; `--config.eval.checkpoint=latest`: the latest in DIR/checkpoints); the `eval` section
comes from the command line's config (defaults of the variant, with overrides). Writes
OUT/metrics.json (OUT defaults to DIR/eval), bar charts (relative_location_error.png,
pose_error.png) and filmstrips and videos of sample episodes under OUT/episodes/; give
another OUT to keep an earlier evaluation.

`--workdirs` evaluates several runs of one model architecture and world (seeds, joint
against inverse-only) in one process, on the same tasks and compiled programs: each
planner that uses a model is reported per run as `greedy@NAME` (NAME the workdir's
folder name), the others (blob, random, oracle) once.
"""

import pathlib

from absl import flags

from poke_jax import locks
from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.experiments import cli
from poke_jax.planning import planners

cli.define_flags()
flags.DEFINE_string('out', None, 'Output directory (default: WORKDIR/eval).')
flags.DEFINE_list('workdirs', [], 'Several training runs to evaluate together (needs --out).')
FLAGS = flags.FLAGS


def load(workdir: str):
  """(config with the command line's eval section, params, description) of one run."""
  config = runner.with_eval_section(checkpoints.load_config(workdir), FLAGS.config)
  params, step = checkpoints.load_params(config, workdir)
  best = config.eval.checkpoint == 'best' and step == checkpoints.best_step(workdir)
  return config, params, f'the {"best" if best else "latest"} parameters (step {step}) of {workdir}'


def main(argv):
  del argv
  if FLAGS.workdirs and FLAGS.workdir:
    raise cli.UserError('give --workdir (one run) or --workdirs (several), not both')
  if FLAGS.workdirs:
    if not FLAGS.out:
      raise cli.UserError('--workdirs needs --out: where the joint evaluation is written')
    names = [pathlib.Path(w).name for w in FLAGS.workdirs]
    if len(set(names)) < len(names):
      raise cli.UserError(f'--workdirs {",".join(FLAGS.workdirs)}: the runs\' folder names '
                          f'label them and must differ')
    config, models = None, {}
    for name, workdir in zip(names, FLAGS.workdirs):
      c, params, what = load(workdir)
      if config is None:
        config = c
      elif planners.planning_key(c) != planners.planning_key(config):
        raise cli.UserError(f'{workdir} differs from {FLAGS.workdirs[0]} in its world or '
                            f'model: runs evaluated together must share both')
      models[name] = params
      print(f'evaluating {what} as {name}')
    out = cli.workdir(FLAGS.out)
    with locks.hold(out, 'evaluate'):
      results = runner.evaluate_models(config, models, out)
  else:
    if not FLAGS.workdir:
      raise cli.UserError('--workdir is required: the training run to evaluate')
    config, params, what = load(FLAGS.workdir)
    out = cli.workdir(FLAGS.out or f'{FLAGS.workdir}/eval')
    print(f'evaluating {what}')
    with locks.hold(out, 'evaluate'):
      results = runner.evaluate(config, params, out)
  print(figures.table(results, metrics.METRICS))
  print(f'wrote {out}/metrics.json, bar charts and episodes/')


if __name__ == '__main__':
  cli.run(main)
