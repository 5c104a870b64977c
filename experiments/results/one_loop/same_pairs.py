"""Whether two datasets hold the same pairs, field by field, split by split:

  python experiments/results/one_loop/same_pairs.py DATA_DIR_A DATA_DIR_B

Prints how many pairs were compared, how many differ in any field, and the largest
difference of the objects' positions after the poke.
"""
import sys

import numpy as np

from poke_jax.data import dataset


def main(a_dir, b_dir):
  a, b = dataset.load(a_dir), dataset.load(b_dir)
  n = differ = 0
  largest = 0.0
  for split in a:
    if len(a[split]) != len(b[split]):
      raise SystemExit(f'{split}: {len(a[split])} pairs against {len(b[split])}')
    for i in range(len(a[split])):
      x, y = a[split][i], b[split][i]
      n += 1
      differ += not all(np.array_equal(x[k], y[k]) for k in x)
      largest = max(largest, float(np.abs(x['object_pos_after'] - y['object_pos_after']).max()))
  print(f'{n} pairs, {differ} differ in some field; largest |object_pos_after| difference {largest:g} m')


if __name__ == '__main__':
  main(*sys.argv[1:3])
