"""The paper's blob baseline: template matching with OpenCV, pokes along the difference.

The object's template is cut from the first image (its pixels' bounding box, found with
the rendered segmentation, as the paper's blob model is given the object); each step
`cv2.matchTemplate` (normalized squared difference) finds it in the current and goal
images, the two image positions are lifted to the table plane at the object's height, and
the poke starts behind the object and runs along the difference vector, its length set
by the distance plus the object's size (capped by the poke-length range); in a world poked
by forces (the plane) it pokes the template's centre along that vector instead. It stops within
`eval.blob_stop` metres or after `eval.max_pokes`. It plans on the host, between the
physics programs that every planner's episodes share (`episodes.run`); the pixel -> table
lifting and the push are two small jit(vmap) programs compiled once per world.
"""

from __future__ import annotations

from typing import Callable

import cv2
import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.planning import planners
from poke_jax.sim import world as world_lib


def _template(rgb: np.ndarray, object_id: np.ndarray, slot: int) -> np.ndarray:
  rows, cols = np.nonzero(object_id == slot)
  if not len(rows):
    return rgb[:3, :3]
  r0, r1 = max(rows.min() - 1, 0), min(rows.max() + 2, rgb.shape[0])
  c0, c1 = max(cols.min() - 1, 0), min(cols.max() + 2, rgb.shape[1])
  return rgb[r0:r1, c0:c1]


def locate(rgb: np.ndarray, template: np.ndarray) -> np.ndarray:
  """Pixel (row, col) of the template's centre at its best match in `rgb`."""
  scores = cv2.matchTemplate(rgb.astype(np.float32), template.astype(np.float32),
                             cv2.TM_SQDIFF_NORMED)
  _, _, (c, r), _ = cv2.minMaxLoc(scores)
  return np.array([r + (template.shape[0] - 1) / 2, c + (template.shape[1] - 1) / 2])


_COMPILED: dict = {}


def _programs(world: world_lib.PokeWorld, poke_length: tuple[float, float]) -> dict:
  """The blob planner's jitted, vmapped geometry for `world`, built once per process."""
  key = (id(world), poke_length)
  if key in _COMPILED:
    return _COMPILED[key][1]
  r = world.renderer

  def lift(pixel, z):
    return r.unproject(pixel, plane_z=z)[:2]

  def push(pixel, goal_pixel, z, size):
    xy, goal = lift(pixel, z), lift(goal_pixel, z)
    # The template's size stands for both the bounding and the footprint radius.
    action = planners.aimed_push(world, xy, goal, size, size, poke_length)[0]
    return action, jnp.linalg.norm(goal - xy)

  def object_size(pixel, corner, z):
    """Half the template's diagonal on the table at the object's spot, in metres."""
    return jnp.linalg.norm(lift(corner, z) - lift(pixel, z)) / jnp.sqrt(2.0)

  fns = dict(push=jax.jit(jax.vmap(push)), object_size=jax.jit(jax.vmap(object_size)))
  _COMPILED[key] = (world, fns)
  return fns


def release(world: world_lib.PokeWorld) -> None:
  """Drops the compiled programs of `world` (see `episodes.release`)."""
  for key in [k for k in _COMPILED if k[0] == id(world)]:
    del _COMPILED[key]


def planner(world: world_lib.PokeWorld, config, first: dict,
            target: np.ndarray) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
  """The blob baseline for a batch of episodes, given their first step on the host
  (`first`: the initial `frame`, `goal_rgb` and the target's start `pos`) and the
  targets' slots [B]: templates are cut from the first images and found in the goal
  images once. Returns act(rgb [B, H, W, 3]) -> (pokes [B, 4], stop [B])."""
  fns = _programs(world, tuple(float(v) for v in config.sim.poke_length))
  frame = first['frame']
  b = len(target)
  templates = [_template(frame.rgb[i], frame.object_id[i], target[i]) for i in range(b)]
  height = first['pos'][:, 2]     # Footprint centre height of each target.
  find = lambda images: np.stack([locate(images[i], templates[i]) for i in range(b)])
  pixel = find(frame.rgb)
  extent = np.array([t.shape[:2] for t in templates], np.float32) / 2
  size = np.asarray(fns['object_size'](pixel, pixel + extent, height))
  goal_pixel = find(first['goal_rgb'])

  def act(rgb):
    action, distance = jax.device_get(fns['push'](find(rgb), goal_pixel, height, size))
    return action, distance < config.eval.blob_stop

  return act
