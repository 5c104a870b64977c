"""`input_pipeline.read_all` against the code before it (stack each chunk, then concatenate
the chunks), on the train split of a dataset: equal arrays, then wall times, alternating.

  python experiments/results/read_all/read_all_compare.py DATA_DIR

The measured run also timed `read_all` filled by 16 threads (a thread pool over the chunks,
since removed): the lines 'new' below; 'new, 1 thread' is the code as it is.
"""
import sys
import time

import numpy as np

from poke_jax.data import dataset
from poke_jax.training import input_pipeline as ip


def stacked_read_all(source, chunk=4096, features=ip.TRAIN_FEATURES):
  parts = [ip.read(source, range(i, min(i + chunk, len(source))), features)
           for i in range(0, len(source), chunk)]
  return {k: np.concatenate([p[k] for p in parts]) for k in features}


def main(data_dir):
  source = dataset.load(data_dir)['train']
  ref, new = stacked_read_all(source), ip.read_all(source)
  for k in ref:
    np.testing.assert_array_equal(ref[k], new[k])
  print('equal', len(source), 'pairs')
  del ref, new
  for _ in range(2):
    for name, fn in (('old', stacked_read_all), ('new, 1 thread', ip.read_all)):
      start = time.perf_counter()
      data = fn(source)
      print(name, f'{time.perf_counter() - start:.2f} s')
      del data


if __name__ == '__main__':
  main(sys.argv[1])
