"""The main job: generate the dataset if needed, train the joint model, evaluate it.

  python -m poke_jax.experiments.train [--workdir runs/default] [--config=...:VARIANT]
      [--config.model.fwd_weight=0]   # inverse-only model

Resumes from the latest checkpoint in the workdir. A finished run ends with a short
closed-loop evaluation (`eval.after_training`: greedy and blob on near and far tasks)
written to WORKDIR/eval/after_training/.
"""

import json

from absl import flags

from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.experiments import cli
from poke_jax.training import trainer

cli.define_flags(default_workdir='runs/default')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  config = FLAGS.config
  summary = trainer.train_and_evaluate(config, workdir)
  print(json.dumps(summary, indent=2))
  short = config.eval.after_training
  if 'validation' in summary and short.num_episodes > 0:  # Training finished.
    params, _ = checkpoints.load_params(config, workdir)
    print(f'closed-loop evaluation: {short.num_episodes} episodes per suite')
    results = runner.evaluate(config, params, workdir / 'eval' / 'after_training',
                              short.suites, short.planners, short.num_episodes)
    print(figures.table(results, metrics.METRICS))
    print(f'evaluation written to {workdir / "eval" / "after_training"}')


if __name__ == '__main__':
  cli.run(main)
