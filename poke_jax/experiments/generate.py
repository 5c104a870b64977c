"""Generates the random-poke dataset into WORKDIR/data (TFDS, array_record).

  python -m poke_jax.experiments.generate --workdir DIR \
      [--config=poke_jax/configs/default.py:VARIANT] [--config.data.backend=mujoco]
"""

from absl import flags

from poke_jax.data import dataset
from poke_jax.experiments import cli

cli.define_flags()
FLAGS = flags.FLAGS


def main(argv):
  del argv
  config = FLAGS.config
  dataset.validate(config)
  workdir = cli.workdir(FLAGS.workdir)
  print(dataset.generate(config, workdir / 'data'))


if __name__ == '__main__':
  cli.run(main)
