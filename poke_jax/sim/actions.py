"""Poke actions: sampling random pokes aimed at objects, for demos, tests and baselines."""

import jax
import jax.numpy as jnp

from poke_jax.sim.world import PokeWorld, State


def random_object_poke(world: PokeWorld, state: State, key: jax.Array,
                       slot: jax.Array | None = None) -> jax.Array:
  """A random poke [x, y, theta, length] whose point p lies on object `slot` (default: a
  random present object) of an MJX state; see `random_poke_on`."""
  pos, _ = world.object_pose(state)
  return random_poke_on(world, state.object_mask, pos, key, slot)


def random_poke_on(world: PokeWorld, mask: jax.Array, pos: jax.Array, key: jax.Array,
                   slot: jax.Array | None = None) -> jax.Array:
  """A random poke on object `slot` (default: random among `mask` [N]) at positions [N, 3].

  p is the object's centre plus an offset within 60% of its footprint radius, theta is
  uniform in [0, 2 pi) and the length uniform in `sim.poke_length`. Works for either
  physics backend, given the object positions.
  """
  k_obj, k_r, k_a, k_theta, k_len = jax.random.split(key, 5)
  if slot is None:
    slot = jax.random.categorical(k_obj, jnp.where(mask, 0.0, -jnp.inf))
  radius = 0.6 * jnp.asarray(world.object_radius)[slot] * jnp.sqrt(jax.random.uniform(k_r))
  angle = jax.random.uniform(k_a, maxval=2 * jnp.pi)
  p = pos[slot, :2] + radius * jnp.stack([jnp.cos(angle), jnp.sin(angle)])
  theta = jax.random.uniform(k_theta, maxval=2 * jnp.pi)
  lo, hi = world.config.poke_length
  length = jax.random.uniform(k_len, minval=lo, maxval=hi)
  return jnp.concatenate([p, jnp.stack([theta, length])])
