"""Poke actions: sampling random pokes aimed at objects, for demos, tests and baselines."""

import jax
import jax.numpy as jnp

from poke_jax.sim.world import PokeWorld, State


def random_object_poke(world: PokeWorld, state: State, key: jax.Array,
                       slot: jax.Array | None = None) -> jax.Array:
  """A random poke [x, y, theta, length] whose point p lies on object `slot` (default: a
  random present object).

  p is the object's centre plus an offset within 60% of its footprint radius, theta is
  uniform in [0, 2 pi) and the length uniform in `sim.poke_length`.
  """
  k_obj, k_r, k_a, k_theta, k_len = jax.random.split(key, 5)
  logits = jnp.where(state.object_mask, 0.0, -jnp.inf)
  if slot is None:
    slot = jax.random.categorical(k_obj, logits)
  pos, _ = world.object_pose(state)
  radius = 0.6 * jnp.asarray(world.object_radius)[slot] * jnp.sqrt(jax.random.uniform(k_r))
  angle = jax.random.uniform(k_a, maxval=2 * jnp.pi)
  p = pos[slot, :2] + radius * jnp.stack([jnp.cos(angle), jnp.sin(angle)])
  theta = jax.random.uniform(k_theta, maxval=2 * jnp.pi)
  lo, hi = world.config.poke_length
  length = jax.random.uniform(k_len, minval=lo, maxval=hi)
  return jnp.concatenate([p, jnp.stack([theta, length])])
