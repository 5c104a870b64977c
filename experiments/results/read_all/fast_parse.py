"""`input_pipeline.read_all` (records parsed by `_parse_into`) against TFDS's decoding
example by example (the code before it), on the train split of a dataset: equal arrays,
then wall times, alternating, alone and beside a thread that holds the GIL in pure Python
as tracing and lowering do (the pipeline compiles the evaluation's programs in such a
thread while training reads its split).

  python experiments/results/read_all/fast_parse.py DATA_DIR [ROUNDS]
"""
import sys
import threading
import time

import numpy as np

from poke_jax.data import dataset
from poke_jax.training import input_pipeline as ip


def tfds_read_all(source, chunk=1024, features=ip.TRAIN_FEATURES):
  """The code before: every example decoded by TFDS, then copied into place."""
  n = len(source)
  first = source[0]
  out = {k: np.empty((n,) + np.shape(first[k]), np.asarray(first[k]).dtype) for k in features}
  for start in range(0, n, chunk):
    examples = source.__getitems__(list(range(start, min(start + chunk, n))))
    for k, array in out.items():
      for i, example in enumerate(examples, start):
        array[i] = example[k]
  return out


def busy(stop: threading.Event) -> None:
  while not stop.is_set():
    sum(i * i for i in range(10_000))


def main(data_dir, rounds=3):
  source = dataset.load(data_dir)['train']
  ref, new = tfds_read_all(source), ip.read_all(source)
  for k in ref:
    np.testing.assert_array_equal(ref[k], new[k])
    assert ref[k].dtype == new[k].dtype, k
  print('equal', len(source), 'pairs,', sum(v.nbytes for v in ref.values()) / 1e9, 'GB')
  del ref, new
  for contended in (False, True):
    stop = threading.Event()
    thread = threading.Thread(target=busy, args=(stop,), daemon=True)
    if contended:
      thread.start()
    for _ in range(rounds):
      for name, fn in (('tfds', tfds_read_all), ('parsed', ip.read_all)):
        start = time.perf_counter()
        data = fn(source)
        print(name, 'beside a busy thread' if contended else 'alone',
              f'{time.perf_counter() - start:.2f} s', flush=True)
        del data
    stop.set()


if __name__ == '__main__':
  main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
