"""How well a pair's object motion names its poke's angle: the angle bin of the most-moved
object's displacement direction against the poke's angle bin, over the executed pokes
that moved an object more than 1 cm.

  python experiments/results/glimpse/angle_from_motion.py DATA_DIR [--split validation]

A reader of the images who saw exactly where the object went, and took the poke's
direction to be the direction it moved, would score this top-1; contact off the object's
centre turns the motion away from the finger's direction. It puts the inverse model's
angle accuracy (teacher-forced, `train` validation) on a scale.
"""

import argparse
import json

import numpy as np

from poke_jax.data import dataset

FIELDS = ('object_pos_before', 'object_pos_after', 'object_mask', 'executed', 'no_poke',
          'poke', 'angle_bin')


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('data_dir')
  parser.add_argument('--split', default='validation')
  parser.add_argument('--angle_bins', type=int, default=36)
  args = parser.parse_args()
  source = dataset.load(args.data_dir)[args.split]
  d = {k: np.stack([np.asarray(source[i][k]) for i in range(len(source))]) for k in FIELDS}
  disp = d['object_pos_after'][..., :2] - d['object_pos_before'][..., :2]
  size = np.linalg.norm(disp, axis=-1) * d['object_mask']
  most = size.argmax(-1)
  n = np.arange(len(most))
  keep = d['executed'] & ~d['no_poke'] & (size[n, most] > 0.01)
  direction = np.arctan2(disp[n, most, 1], disp[n, most, 0])[keep]
  theta = d['poke'][keep, 2]
  off = np.abs(np.degrees(np.angle(np.exp(1j * (direction - theta)))))
  b = args.angle_bins
  guess = np.floor(direction % (2 * np.pi) / (2 * np.pi) * b).astype(int) % b
  label = d['angle_bin'][keep]
  apart = np.abs((guess - label + b // 2) % b - b // 2)
  print(json.dumps(dict(
      data_dir=args.data_dir, split=args.split, pairs=int(len(most)), moved=int(keep.sum()),
      off_deg_median=round(float(np.median(off)), 1), off_deg_mean=round(float(off.mean()), 1),
      off_deg_p90=round(float(np.percentile(off, 90)), 1),
      top1=round(float(np.mean(apart == 0)), 4), within_1=round(float(np.mean(apart <= 1)), 4),
      chance=round(1 / b, 4))))


if __name__ == '__main__':
  main()
