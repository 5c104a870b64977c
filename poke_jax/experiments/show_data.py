"""Writes pictures of a generated poke dataset: pairs with pokes and outcome histograms.

  python -m poke_jax.experiments.show_data --workdir DIR [--split train] [--num_pairs 16]

Reads DIR/data (written by `generate`); the config is the one the dataset was built with.
"""

from absl import flags

from poke_jax import viz
from poke_jax.data import dataset
from poke_jax.data import figures
from poke_jax.experiments import cli

flags.DEFINE_string('workdir', None, 'Directory whose data/ holds the dataset.')
flags.DEFINE_enum('split', 'train', dataset.SPLITS, 'Split to show.')
flags.DEFINE_integer('num_pairs', 16, 'Pairs in the grid.')
flags.DEFINE_integer('max_histogram', 20000, 'Most examples read for the histograms.')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  config = dataset.stored_config(workdir / 'data')
  source = dataset.load(workdir / 'data')[FLAGS.split]
  if FLAGS.num_pairs <= 0:
    raise cli.UserError('--num_pairs must be positive')
  n = len(source)
  pick = sorted({int(i) for i in range(0, n, max(1, n // FLAGS.num_pairs))})[:FLAGS.num_pairs]
  grid = figures.pair_grid([source[i] for i in pick], config)
  every = range(0, n, max(1, n // FLAGS.max_histogram))
  hist = figures.outcome_histograms([source[i] for i in every], config)
  for name, image in ((f'data_{FLAGS.split}_pairs.png', grid),
                      (f'data_{FLAGS.split}_histograms.png', hist)):
    print(f'wrote {viz.write_png(workdir / name, image)}')


if __name__ == '__main__':
  cli.run(main)
