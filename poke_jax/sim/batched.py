"""The world's functions for batches of worlds, jitted once per world.

Data collection, the demo, the benchmark and the tests all step many worlds at once
through the same programs: `jitted(world)` builds them (the world's *_batch functions,
and a renderer, random pokes and poses vmapped over the batch); `world_at` takes one world
out of a batch.
"""

from __future__ import annotations

import functools
from typing import Callable

import jax

from poke_jax.sim import actions
from poke_jax.sim import render as render_lib
from poke_jax.sim import world as world_lib


def jitted(world: world_lib.PokeWorld) -> dict[str, Callable]:
  """The world's functions for batches of worlds, jitted, keyed by name: reset, place, poke,
  poke_or_place (the *_batch functions), render, random_pokes, pose (vmapped over qpos and geom poses,
  so that they work for either MJX implementation). `reset` is the scene sampler's program
  followed by `place`'s, so that the settling, a minute's compile on a CPU, compiles once
  for both."""
  sample = jax.jit(jax.vmap(world.sample_scene))
  place = jax.jit(world.place_batch)

  def reset(keys):
    return place(*sample(keys))

  def pose(state):
    return jax.vmap(world.pose_from_qpos)(state.data.qpos)

  def random_pokes(state, key):
    keys = jax.random.split(key, state.object_mask.shape[0])
    pos, _ = pose(state)
    return jax.vmap(actions.random_poke_on, (None, 0, 0, 0))(world, state.object_mask, pos, keys)

  return dict(reset=reset, place=place,
              poke=jax.jit(world.poke_batch),
              poke_or_place=jax.jit(world.poke_or_place_batch),
              render=jax.jit(world.render_batch, compiler_options=render_lib.COMPILER_OPTIONS),
              random_pokes=jax.jit(random_pokes), pose=jax.jit(pose))


@functools.partial(jax.jit, static_argnums=1)
def world_at(batch, index: int):
  """World `index` of a batched pytree (a State, a Frame), sliced in one program:
  indexing each leaf outside `jit` compiles a program per leaf shape, about a hundred for
  MJX's data."""
  return jax.tree_util.tree_map(lambda x: x[index], batch)
