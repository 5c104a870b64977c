"""The main job: generate the dataset if needed, train the joint model, evaluate it.

  python -m poke_jax.experiments.train [--workdir runs/default] [--config=...:VARIANT]
      [--config.model.fwd_weight=0]   # inverse-only model

Resumes from the latest checkpoint in the workdir.
"""

import json

from absl import flags

from poke_jax.experiments import cli
from poke_jax.training import trainer

cli.define_flags(default_workdir='runs/default')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  summary = trainer.train_and_evaluate(FLAGS.config, workdir)
  print(json.dumps(summary, indent=2))


if __name__ == '__main__':
  cli.run(main)
