"""Pictures of a poke dataset: pairs with their pokes drawn, and outcome histograms."""

from __future__ import annotations

import numpy as np

from poke_jax import viz
from poke_jax.sim import render as render_lib
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib


def camera(config) -> render_lib.Renderer:
  """The dataset's camera (no physics compiled), to project pokes into its images."""
  names = scene.resolve_objects(config.sim.objects, scene.assets_path(config.sim))
  model = scene.build_model(names[:1], scene.assets_path(config.sim))
  return render_lib.Renderer(model, config.render.camera, config.render.height,
                             config.render.width)


def pair_grid(examples, config, columns: int = 4) -> np.ndarray:
  """Before | after tiles of dataset examples, the poke p1 -> p2 drawn on the before-image
  and the label bins written on it."""
  renderer = camera(config)
  scale = max(1, 192 // config.render.height)
  tiles = []
  for ex in examples:
    before = viz.upscale(np.asarray(ex['image_before']), scale)
    after = viz.upscale(np.asarray(ex['image_after']), scale)
    if ex['executed']:
      p1, p2 = (np.append(np.asarray(p), config.sim.poke_height + 0.01)
                for p in world_lib.poke_endpoints(np.asarray(ex['poke'])))
      rc = np.asarray(renderer.project(np.stack([p1, p2])))
      before = viz.draw_arrow(before, rc[0], rc[1], scale)
      text = [f'loc {ex["location_bin"]} ang {ex["angle_bin"]} len {ex["length_bin"]}']
    if ex['no_poke']:
      text = [f'no poke (len {ex["length_bin"]})']
    before = viz.caption(before, text + [f'ep {ex["episode_id"]} step {ex["step"]}'])
    tiles.append(np.concatenate([before, np.full((before.shape[0], 2, 3), 255, np.uint8), after], 1))
  return viz.grid(tiles, columns=columns // 2 or 1, pad=6)


def outcome_histograms(examples, config) -> np.ndarray:
  """Histograms: most-moved object's translation (cm) and rotation (deg), and label bins."""
  shift, turn, loc, ang, length = [], [], [], [], []
  for ex in examples:
    m = np.asarray(ex['object_mask'])
    if ex['executed']:
      d = np.linalg.norm(np.asarray(ex['object_pos_after']) - ex['object_pos_before'], axis=-1)[m]
      dot = np.abs(np.sum(np.asarray(ex['object_quat_after']) * ex['object_quat_before'], -1))[m]
      shift.append(100 * d.max(initial=0))
      turn.append(np.degrees(2 * np.arccos(np.clip(dot, 0, 1))).max(initial=0))
    loc.append(ex['location_bin'])
    ang.append(ex['angle_bin'])
    length.append(ex['length_bin'])
  d = config.data
  panels = [viz.histogram(np.asarray(shift), 30, 'translation per poke (cm)'),
            viz.histogram(np.asarray(turn), 30, 'rotation per poke (deg)'),
            viz.histogram(np.asarray(loc), np.arange(d.location_grid ** 2 + 1) - 0.5,
                          f'location bin ({d.location_grid}x{d.location_grid})'),
            viz.histogram(np.asarray(ang), np.arange(d.angle_bins + 1) - 0.5, 'angle bin'),
            viz.histogram(np.asarray(length), np.arange(d.length_bins + 2) - 0.5,
                          f'length bin ({d.length_bins} = no poke)')]
  panels.append(np.full_like(panels[0], 255))
  return viz.grid(panels, columns=3)
