"""Open-loop accuracy of the inverse model's greedy decoding, with and without symmetry views.

  python experiments/decode_accuracy.py --views none,flips,dihedral [--split validation] RUN...

For each training run (a workdir) and each group of `--views` (`eval.symmetry`'s values),
decodes every pair of the run's dataset split as the greedy planner does
(`PokeModel.decode`: location, then angle given it, then length given both) and prints
one JSON line: the decoded location's top-1 and its share within one bin of the label
(the 3 x 3 bins around it), the decoded angle's top-1 (decoded at the decoded location,
not the label's), the length's top-1 (*no poke* included), and no-poke recall and false
(pairs decoded as *no poke* among the no-poke pairs and among the others). Unlike
training's validation figures, nothing is teacher-forced.

Over the executed pokes it also gives how far (pixels, mean and median) the decoded poke
point lies from the poke's own pixel (`poke_pixel`): at the decoded bin's centre, as greedy
pokes (`location_px`), and at the mean of the bin centres of the 3 x 3 bins around it
weighted by the location head's probabilities (`location_local_mean_px`, a sub-bin
decoding), beside the figure of the label's own bin centre (`label_centre_px`, what a
perfect classifier of the bins gives); where the decoded stroke ends against where the
pair's ends (`end_px`; `end_across_px`, across the decoded stroke: how far to one side of
the push it passes); and its theta's error (`angle_deg`; `angle_deg_location_right`, on
the pairs whose location it decodes right), beside how far theta is from the direction
in which the pair's most-moved object moved (`displacement_angle_deg`, ground truth: what
the objects' motion alone tells of theta).
"""

import argparse
import json
import pathlib

import jax
import numpy as np

from poke_jax.data import dataset
from poke_jax.data import labels
from poke_jax.evaluation import checkpoints
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.training import input_pipeline


def decode_split(config, params, data: dict, views: str, batch: int = 64) -> dict:
  model = networks.make_model(config)
  decode = jax.jit(lambda p, a, b: model.apply({'params': p}, a, b, views=views,
                                               method=poke_model.PokeModel.decode))
  n = len(data['location_bin'])
  out = [decode(params, data['image_before'][i:i + batch], data['image_after'][i:i + batch])
         for i in range(0, n, batch)]
  loc, ang, length = (np.concatenate([np.asarray(o[0][k]) for o in out]) for k in range(3))
  loc_probs = np.concatenate([np.asarray(o[1][0]) for o in out])
  g = config.data.location_grid
  true_loc, true_ang, true_len = data['location_bin'], data['angle_bin'], data['length_bin']
  near = np.maximum(np.abs(loc // g - true_loc // g), np.abs(loc % g - true_loc % g)) <= 1
  no_poke = config.data.length_bins
  stop, is_stop = length == no_poke, true_len == no_poke
  # The decoded poke point's distance to the poke's own pixel, over the executed pokes.
  bins = labels.Bins.from_config(config)
  h, w = data['image_before'].shape[1:3]
  centres = np.asarray(labels.location_centre(bins, np.arange(g * g), h, w))   # [L, 2]
  row, col = np.divmod(loc, g)
  dr, dc = np.meshgrid(np.arange(-1, 2), np.arange(-1, 2), indexing='ij')
  rows, cols = row[:, None] + dr.reshape(-1), col[:, None] + dc.reshape(-1)      # [n, 9]
  inside = (rows >= 0) & (rows < g) & (cols >= 0) & (cols < g)
  window = np.clip(rows, 0, g - 1) * g + np.clip(cols, 0, g - 1)
  weight = np.where(inside, np.take_along_axis(loc_probs, window, 1), 0.0)
  local_mean = (np.einsum('nk,nkc->nc', weight, centres[window])
                / np.maximum(weight.sum(1, keepdims=True), 1e-12))
  poked = np.asarray(data['executed'], bool) & ~is_stop
  pixel = data['poke_pixel'][poked]
  error = lambda points: np.linalg.norm(points[poked] - pixel, axis=-1)
  # The strokes in the image (the camera looks straight down: world x is the column, world
  # y the row upwards), from the decoded bins and from the pair's own poke.
  px_per_m = _pixels_per_metre(config)
  def stroke(point, theta, length):
    u = np.stack([-np.sin(theta), np.cos(theta)], -1)        # (row, col) of (cos, sin).
    return point + 0.5 * (length * px_per_m)[:, None] * u, u
  angle_c, length_c = (np.asarray(f(bins, b)) for f, b in (
      (labels.angle_centre, ang), (labels.length_centre, np.minimum(length, no_poke - 1))))
  end, u = stroke(centres[loc][poked], angle_c[poked], length_c[poked])
  true_end, _ = stroke(pixel, data['poke'][poked, 2], data['poke'][poked, 3])
  off = true_end - end
  turn = _angle_deg(angle_c[poked], data['poke'][poked, 2])
  pixel_figures = {name: dict(mean=float(np.mean(e)), median=float(np.median(e)))
                   for name, e in (('location_px', error(centres[loc])),
                                   ('location_local_mean_px', error(local_mean)),
                                   ('label_centre_px', error(centres[true_loc])),
                                   ('end_px', np.linalg.norm(off, axis=-1)),
                                   ('end_across_px', np.abs(off[:, 0] * u[:, 1]
                                                            - off[:, 1] * u[:, 0])),
                                   ('angle_deg', turn),
                                   ('angle_deg_location_right',
                                    turn[(loc == true_loc)[poked]]),
                                   ('displacement_angle_deg', _displacement_turn(data)[poked]))}
  return dict(pairs=int(n), location_acc=float(np.mean(loc == true_loc)),
              location_within_1=float(np.mean(near)),
              angle_acc=float(np.mean(ang == true_ang)),
              length_acc=float(np.mean(length == true_len)),
              no_poke_recall=float(np.mean(stop[is_stop])),
              no_poke_false=float(np.mean(stop[~is_stop])),
              executed_pokes=int(poked.sum()), **pixel_figures)


def _displacement_turn(data: dict) -> np.ndarray:
  """Per pair, the angle (deg) between the poke's theta and the direction in which its
  most-moved object moved (ground truth): how well the objects' motion alone tells theta."""
  shift = data['object_pos_after'][..., :2] - data['object_pos_before'][..., :2]
  moved = np.linalg.norm(shift, axis=-1) * data['object_mask']
  d = shift[np.arange(len(shift)), np.argmax(moved, -1)]
  heading = np.arctan2(d[:, 1], d[:, 0])
  return _angle_deg(heading, data['poke'][:, 2])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
  """The angle (deg, 0 to 180) between directions `a` and `b` (rad)."""
  return np.degrees(np.abs(np.angle(np.exp(1j * (a - b)))))


def _pixels_per_metre(config) -> float:
  """Image pixels per metre on the table plane at the image's centre (default camera)."""
  from poke_jax.sim import world as world_lib   # pylint: disable=g-import-not-at-top
  renderer = world_lib.PokeWorld(config.sim, config.render, pool=0).renderer
  a, b = (np.asarray(renderer.project(np.array(p, np.float32))) for p in
          ([0.0, 0.0, 0.0], [0.1, 0.0, 0.0]))
  return float(np.linalg.norm(b - a) / 0.1)


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('runs', nargs='+')
  parser.add_argument('--views', default='none,dihedral')
  parser.add_argument('--split', default='validation')
  args = parser.parse_args()
  for run in args.runs:
    config = checkpoints.load_config(run)
    params, step = checkpoints.load_params(config, run)
    data_dir = config.train.data_dir or str(pathlib.Path(run) / 'data')
    data = input_pipeline.read_all(dataset.load(data_dir)[args.split],
                                   features=input_pipeline.TRAIN_FEATURES + (
                                       'poke_pixel', 'object_pos_before', 'object_pos_after',
                                       'object_mask'))
    for views in args.views.split(','):
      figures = decode_split(config, params, data, views)
      print(json.dumps(dict(run=run, step=step, split=args.split, views=views, **figures)),
            flush=True)


if __name__ == '__main__':
  main()
