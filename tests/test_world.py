"""The pure functions jit and vmap over a batch of worlds on CPU."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import BATCH
from poke_jax.configs import default
from poke_jax.sim import batched
from poke_jax.sim import rotations
from poke_jax.sim import world as world_lib


@pytest.fixture(scope='module')
def rollout(fns):
  keys = jax.random.split(jax.random.key(0), BATCH)
  state = fns['reset'](keys)
  action = fns['random_pokes'](state, jax.random.key(1))
  after = fns['poke'](state, action)
  return state, action, after


def test_reset_poke_render_shapes_and_values(world, fns, rollout, tiny_config):
  state, action, after = rollout
  n = world.num_slots
  assert state.object_mask.shape == (BATCH, n)
  counts = np.asarray(state.object_mask).sum(1)
  assert counts.min() >= tiny_config.sim.min_objects
  assert counts.max() <= tiny_config.sim.num_objects
  assert action.shape == (BATCH, 4)
  assert np.all(np.isfinite(np.asarray(after.data.qpos)))
  frame = fns['render'](after)
  h, w = tiny_config.render.height, tiny_config.render.width
  assert frame.rgb.shape == (BATCH, h, w, 3) and frame.rgb.dtype == jnp.uint8
  assert frame.depth.shape == frame.geom_id.shape == frame.object_id.shape == (BATCH, h, w)
  # Every present object is seen, and only present objects are.
  seen = np.zeros((BATCH, n), bool)
  ids = np.asarray(frame.object_id)
  for b in range(BATCH):
    seen[b, np.unique(ids[b][ids[b] >= 0])] = True
  np.testing.assert_array_equal(seen, np.asarray(after.object_mask))


def test_reset_is_deterministic_and_varied(fns):
  keys = jax.random.split(jax.random.key(3), BATCH)
  a, b = fns['reset'](keys), fns['reset'](keys)
  np.testing.assert_array_equal(np.asarray(a.data.qpos), np.asarray(b.data.qpos))
  pos, _ = fns['pose'](a)
  xy = np.asarray(pos)[np.asarray(a.object_mask)][:, :2]
  assert len(np.unique(np.round(xy, 4), axis=0)) == len(xy)


def test_objects_rest_after_poke(world, rollout, tiny_config):
  _, _, after = rollout
  steps = np.asarray(after.num_steps)
  cfg = tiny_config.sim
  fixed = cfg.descend_steps + cfg.push_steps + cfg.lift_steps
  assert np.all(steps >= fixed + cfg.min_settle_steps)
  assert np.all(steps <= fixed + cfg.settle_steps)
  at_rest = np.asarray(jax.vmap(world.at_rest)(after))
  capped = steps == fixed + cfg.settle_steps
  assert np.all(at_rest | capped)


def test_compiled_once_for_repeated_calls(fns, rollout):
  state, action, _ = rollout
  before = fns['poke']._cache_size()
  fns['poke'](state, action)
  assert fns['poke']._cache_size() == before == 1


def test_bad_world_config_is_a_clear_error():
  config = default.get_config('tiny')
  with config.unlocked():
    config.sim.num_objects = 9
  with pytest.raises(ValueError, match='num_objects=9 exceeds'):
    world_lib.PokeWorld(config.sim, config.render)
  config = default.get_config('tiny')
  with pytest.raises(ValueError, match='pool 3 does not exist'):
    world_lib.PokeWorld(config.sim, config.render, pool=3)


def test_jittered_layout_moves_each_object_a_little(world, rollout):
  """The layout of a no-poke pair's second scene: every object within the radius of where
  it stood and turned within the bound; a knocked-over object refuses the jitter."""
  state = batched.world_at(rollout[0], 0)
  qpos = state.data.qpos
  radius, turn = 0.015, 0.5
  xy, yaw, upright = jax.jit(world.jittered_layout, static_argnums=(2, 3))(
      qpos, jax.random.key(3), radius, turn)
  idx = world.qpos_adr[:, None]
  shift = np.linalg.norm(np.asarray(xy) - np.asarray(qpos[idx + np.arange(2)]), axis=-1)
  assert np.all(shift <= radius + 1e-6) and np.any(shift > 0)
  heading = rotations.yaw_from_quat(qpos[idx + 3 + np.arange(4)])
  turned = np.angle(np.exp(1j * (np.asarray(yaw) - np.asarray(heading))))
  assert np.all(np.abs(turned) <= turn + 1e-6)
  assert bool(upright)
  slot = int(np.argmax(np.asarray(state.object_mask)))
  tipped = qpos.at[world.qpos_adr[slot] + 3 + np.arange(4)].set(
      jnp.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]))   # On its side.
  assert not bool(world.jittered_layout(tipped, jax.random.key(3), radius, turn)[2])


def test_a_batch_checks_for_busy_worlds_at_least_every_step(tiny_config):
  config = tiny_config.copy_and_resolve_references()
  with config.unlocked():
    config.sim.steps_per_check = 0
  with pytest.raises(ValueError, match='steps_per_check=0 must be at least 1'):
    world_lib.PokeWorld(config.sim, config.render)


def test_poke_or_place_is_the_poke_or_the_placement(tiny_config, fns, rollout):
  """One loop of physics steps for both: the worlds placed again end as `place_batch`
  leaves them, the others as `poke_batch` does, each world taking its own steps (up to the
  rounding of two compiled programs: 10 um, 0.1 mm/s, far below the rest speed). The loop
  checks for busy worlds every 3 steps (`sim.steps_per_check`), `fns`' every step: how
  often a batch checks changes no world's steps."""
  config = tiny_config.copy_and_resolve_references()
  with config.unlocked():
    config.sim.steps_per_check = 3
  world = world_lib.PokeWorld(config.sim, config.render)
  state, action, after = rollout
  place = np.arange(BATCH) % 3 == 0
  keys = jax.random.split(jax.random.key(4), BATCH)
  xy, yaw, _ = jax.vmap(lambda q, k: world.jittered_layout(q, k, 0.02, 0.5))(
      state.data.qpos, keys)
  both = jax.jit(world.poke_or_place_batch)(state, action, jnp.asarray(place), xy, yaw)
  placed = fns['place'](state.object_mask, xy, yaw)
  for name, tol in (('qpos', 1e-5), ('qvel', 1e-4)):
    want = np.where(place[:, None], getattr(placed.data, name), getattr(after.data, name))
    np.testing.assert_allclose(np.asarray(getattr(both.data, name)), want, atol=tol,
                               err_msg=name)
  np.testing.assert_array_equal(
      np.asarray(both.num_steps), np.where(place, placed.num_steps, after.num_steps))
  assert np.asarray(placed.num_steps)[place].max() < np.asarray(after.num_steps).max()
