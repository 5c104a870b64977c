"""The main job. Model training (inverse + forward model) is not implemented yet; until it
is, this runs the world demo: random pokes in a batch of worlds, written as pictures.

  python -m poke_jax.experiments.train [--workdir runs/default] [--config=...:VARIANT]
"""

from absl import flags

from poke_jax.experiments import cli
from poke_jax.sim import demo

cli.define_flags(default_workdir='runs/default')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  print('training is not implemented yet; running the world demo')
  for path in demo.write_world_pictures(FLAGS.config, workdir):
    print(f'wrote {path}')


if __name__ == '__main__':
  cli.run(main)
