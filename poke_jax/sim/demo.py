"""The world demo: random pokes in a batch of worlds, as before/after pictures.

Library code behind `python -m poke_jax.experiments.show_world` (and, until training
exists, `train`), importable from notebooks.
"""

from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np

from poke_jax import viz
from poke_jax.sim import batched
from poke_jax.sim import render as render_lib
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds

OVERVIEW_GROUPS = (0, 1, 2, 4)  # World, objects, robot scenery, finger.


def poke_rollout(world: world_lib.PokeWorld, key: jax.Array, num_worlds: int,
                 num_pokes: int):
  """Resets `num_worlds` worlds and applies `num_pokes` random object pokes to each.

  Returns:
    (frames, actions, states): frames[k] is the batch Frame before poke k (k = num_pokes
    is the last after-image), actions[k] the [B, 4] poke, states[k] the State.
  """
  fns = batched.jitted(world)
  k_reset, k_poke = jax.random.split(key)
  state = fns['reset'](jax.random.split(k_reset, num_worlds))
  frames, acts, states = [fns['render'](state)], [], [state]
  for k in jax.random.split(k_poke, num_pokes):
    a = fns['random_pokes'](state, k)
    state = fns['poke'](state, a)
    acts.append(a)
    frames.append(fns['render'](state))
    states.append(state)
  return frames, acts, states


def poke_grid(world: world_lib.PokeWorld, frames, acts, scale: int = 4) -> np.ndarray:
  """One row per world: its images before and after each poke, pokes drawn as arrows."""
  renderer = world.renderer
  tiles = []
  num_worlds = frames[0].rgb.shape[0]
  for b in range(num_worlds):
    for k, frame in enumerate(frames):
      image = viz.upscale(np.asarray(frame.rgb[b]), scale)
      if k < len(acts):
        p1, p2 = world_lib.poke_endpoints(acts[k][b])
        z = jnp.full(1, world.config.poke_height + 0.01)
        rc = np.asarray(renderer.project(jnp.stack([jnp.append(p1, z), jnp.append(p2, z)])))
        image = viz.draw_arrow(image, rc[0], rc[1], scale)
      tiles.append(image)
  return viz.grid(tiles, columns=len(frames))


def overview_image(world: world_lib.PokeWorld, state: world_lib.State, height: int = 360,
                   width: int = 480) -> np.ndarray:
  """The arena, objects and Baxter-style robot from the `overview` camera (one world)."""
  renderer = render_lib.Renderer(world.mj_model, 'overview', height, width,
                                 groups=OVERVIEW_GROUPS, shadows=True,
                                 geom_object=world.geom_object)
  frame = jax.jit(renderer, compiler_options=render_lib.COMPILER_OPTIONS)(
      state.data.geom_xpos, state.data.geom_xmat)
  return np.asarray(frame.rgb)


def write_world_pictures(config: ml_collections.ConfigDict, workdir: pathlib.Path,
                         world: world_lib.PokeWorld | None = None) -> list[pathlib.Path]:
  """Writes `world_pokes.png` (before/after grid) and `world_overview.png` to `workdir`."""
  world = world or worlds.make(config.sim, config.render)
  frames, acts, states = poke_rollout(world, jax.random.key(config.seed),
                                      config.demo.num_worlds, config.demo.num_pokes)
  scale = max(1, 256 // config.render.height)
  first = batched.world_at(states[0], 0)
  return [viz.write_png(workdir / 'world_pokes.png', poke_grid(world, frames, acts, scale)),
          viz.write_png(workdir / 'world_overview.png', overview_image(world, first))]
