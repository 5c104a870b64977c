"""Writes pictures of the poking world: before/after pokes and an overview with the robot.

  python -m poke_jax.experiments.show_world --workdir /tmp/world \
      [--config=poke_jax/configs/default.py:tiny] [--config.demo.num_worlds=4]
"""

from absl import flags

from poke_jax.experiments import cli
from poke_jax.sim import demo

cli.define_flags()
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  for path in demo.write_world_pictures(FLAGS.config, workdir):
    print(f'wrote {path}')


if __name__ == '__main__':
  cli.run(main)
