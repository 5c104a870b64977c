"""Closed-loop evaluation of a trained model on the task suites.

  python -m poke_jax.experiments.evaluate --workdir DIR \
      [--config.eval.suites=near,far] [--config.eval.planners=greedy,blob] \
      [--config.eval.num_episodes=64] [--out OUT]

Loads DIR/config.json and the parameters training kept for the lowest validation loss
(DIR/best; `--config.eval.checkpoint=latest`: the latest in DIR/checkpoints); the `eval` section
comes from the command line's config (defaults of the variant, with overrides). Writes
OUT/metrics.json (OUT defaults to DIR/eval), bar charts (relative_location_error.png,
pose_error.png) and filmstrips and videos of sample episodes under OUT/episodes/; give
another OUT to keep an earlier evaluation.
"""

from absl import flags

from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.experiments import cli

cli.define_flags()
flags.DEFINE_string('out', None, 'Output directory (default: WORKDIR/eval).')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  if not FLAGS.workdir:
    raise cli.UserError('--workdir is required: the training run to evaluate')
  config = runner.with_eval_section(checkpoints.load_config(FLAGS.workdir), FLAGS.config)
  params, step = checkpoints.load_params(config, FLAGS.workdir)
  out = cli.workdir(FLAGS.out or f'{FLAGS.workdir}/eval')
  best = config.eval.checkpoint == 'best' and step == checkpoints.best_step(FLAGS.workdir)
  print(f'evaluating the {"best" if best else "latest"} parameters (step {step}) of '
        f'{FLAGS.workdir}')
  results = runner.evaluate(config, params, out)
  print(figures.table(results, metrics.METRICS))
  print(f'wrote {out}/metrics.json, bar charts and episodes/')


if __name__ == '__main__':
  cli.run(main)
