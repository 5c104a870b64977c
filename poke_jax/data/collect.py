"""Random-poke data collection, as in the paper, on either physics backend.

Each episode is a fresh scene (`PokeWorld.reset`) followed by `pokes_per_episode` pokes,
each after-image being the next before-image. The poke point p is drawn uniformly among
the pixels that show an object (the rendered segmentation plays the Kinect point cloud's
part), p itself is where that pixel's ray meets the object, theta is uniform in
[0, 2 pi) and the length uniform in `sim.poke_length`. A `data.no_poke_fraction` of the
steps executes nothing: after-image = before-image, length bin `no_poke`.

Backends: `mjx` (MJX under jit(vmap), for GPUs; the batch of worlds is sharded over all
local devices) and `mujoco` (the C engine through `CpuPhysics`, for CPUs); both render
with the same JAX renderer. Randomness is derived from (seed, episode id, step) alone, so
the random draws do not depend on the batch size or the number of devices (the mjx
physics may differ by float rounding between per-device batch shapes).
"""

from __future__ import annotations

from typing import Iterator

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from poke_jax.data import labels
from poke_jax.sim import cpu_physics
from poke_jax.sim import probes
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib

BACKENDS = ('mjx', 'mujoco')


def default_backend() -> str:
  """mjx on accelerators, the MuJoCo C engine on CPUs."""
  return 'mujoco' if jax.default_backend() == 'cpu' else 'mjx'


def sample_poke(world: world_lib.PokeWorld, frame, key: jax.Array):
  """A random poke on a random object pixel of one rendered frame.

  Returns:
    (action [4] = x, y, theta, length; pixel [2] = row, col of p; found: whether any
    object pixel was visible; if not, p is a random point of the arena).
  """
  k_pix, k_theta, k_len, k_free = jax.random.split(key, 4)
  renderer = world.renderer
  on_object = frame.object_id.reshape(-1) >= 0
  index = jax.random.categorical(k_pix, jnp.where(on_object, 0.0, -jnp.inf))
  origins, dirs = renderer.pixel_rays(renderer.default_params())
  hit = origins[index] + frame.distance.reshape(-1)[index] * dirs[index]
  found = jnp.any(on_object)
  half = world.config.arena_half
  free = jax.random.uniform(k_free, (2,), minval=-half, maxval=half)
  p = jnp.where(found, hit[:2], free)
  pixel = jnp.where(found, jnp.stack(jnp.divmod(index, renderer.width)).astype(jnp.float32),
                    renderer.project(jnp.append(free, 0.0)))
  theta = jax.random.uniform(k_theta, maxval=2 * jnp.pi)
  lo, hi = world.config.poke_length
  length = jax.random.uniform(k_len, minval=lo, maxval=hi)
  return jnp.concatenate([p, jnp.stack([theta, length])]), pixel, found


def keep_where(skip, old, new):
  """Per world of a batch: `old` where skip [B] is True, else `new` (numpy or JAX pytrees)."""
  xp = np if isinstance(jax.tree_util.tree_leaves(old)[0], np.ndarray) else jnp
  return jax.tree_util.tree_map(
      lambda a, b: xp.where(xp.asarray(skip).reshape((-1,) + (1,) * (a.ndim - 1)), a, b),
      old, new)


class _MjxBackend:
  """MJX on batches of worlds. With the 'jax' implementation the worlds are sharded over the
  local devices (computation follows the sharding of the reset keys and the actions;
  batches are padded to a multiple of the device count by `Collector`); Warp's kernels run
  on the first device."""

  def __init__(self, world):
    self.world = world
    self.fns = probes.batched(world)
    devices = np.asarray(jax.local_devices() if world.impl == 'jax' else jax.local_devices()[:1])
    self.sharding = NamedSharding(Mesh(devices, ('worlds',)), P('worlds'))
    self.batch_multiple = devices.size

  def reset(self, keys):
    return self.fns['reset'](jax.device_put(keys, self.sharding))

  def poke(self, state, actions, skip):
    actions, skip = jax.device_put((actions, jnp.asarray(skip)), self.sharding)
    return self.world.select(skip, state, self.fns['poke'](state, actions))

  def pose(self, state):
    return tuple(np.asarray(x) for x in self.fns['pose'](state))

  def geoms(self, state):
    return state.data.geom_xpos, state.data.geom_xmat


class _CpuBackend:
  batch_multiple = 1

  def __init__(self, world, num_threads):
    self.physics = cpu_physics.CpuPhysics(world, num_threads or None)

  def reset(self, keys):
    return self.physics.reset(keys)

  def poke(self, state, actions, skip):
    new = self.physics.poke(state, actions)
    qpos, qvel, steps = keep_where(skip, (state.qpos, state.qvel, np.zeros_like(new.num_steps)),
                                   (new.qpos, new.qvel, new.num_steps))
    return cpu_physics.CpuState(qpos, qvel, state.object_mask, steps)

  def pose(self, state):
    return self.physics.object_pose(state)

  def geoms(self, state):
    return self.physics.geom_poses(state)


class Collector:
  """Generates poke examples for episodes of one object pool."""

  def __init__(self, config: ml_collections.ConfigDict, pool: int, backend: str):
    if backend not in BACKENDS:
      raise ValueError(f'unknown physics backend {backend!r}: choose one of {BACKENDS}')
    self.config = config
    impl = world_lib.resolve_impl(config.data.mjx_impl) if backend == 'mjx' else 'jax'
    self.world = world_lib.PokeWorld(config.sim, config.render, pool, impl)
    self.bins = labels.Bins.from_config(config)
    self.backend = (_MjxBackend(self.world) if backend == 'mjx'
                    else _CpuBackend(self.world, config.data.num_threads))
    library = tuple(scene.object_library(config.sim.assets_dir or scene.ASSETS_DIR))
    self.library_ids = np.array([library.index(n) for n in self.world.object_names], np.int32)
    world = self.world
    h, w = config.render.height, config.render.width
    def render_one(xpos, xmat, episode_key, image_key):
      # Domain randomization (off by default) is drawn once per episode, so that both
      # images of a pair share camera and light; sensor noise is drawn per image.
      # The finger is parked out of view in every dataset image: render without it.
      params = world.randomized_render_params(jax.random.fold_in(episode_key, -1 % 2**31))
      return world.scene_renderer(xpos, xmat, params, image_key)

    render = jax.vmap(render_one)

    def sample(frames, keys):
      action, pixel, found = jax.vmap(lambda f, k: sample_poke(world, f, k))(frames, keys)
      return dict(action=action, pixel=pixel, found=found,
                  location_bin=labels.location_bin(self.bins, pixel, h, w),
                  angle_bin=labels.angle_bin(self.bins, action[:, 2]),
                  length_bin=labels.length_bin(self.bins, action[:, 3]))

    self._render = jax.jit(render)
    self._sample = jax.jit(sample)

  def _compact(self, mask, pos, quat):
    """Present objects first, padded to num_objects: ids, mask, positions, quaternions."""
    k = self.config.sim.num_objects
    order = np.argsort(~mask, axis=1, kind='stable')[:, :k]
    take = lambda x: np.take_along_axis(x, order.reshape(order.shape + (1,) * (x.ndim - 2)), 1)
    present = take(mask)
    ids = np.where(present, self.library_ids[order], -1).astype(np.int32)
    return ids, present, take(pos).astype(np.float32), take(quat).astype(np.float32)

  def episodes(self, episode_ids: np.ndarray,
               pad_to: int = 0) -> Iterator[dict[str, np.ndarray]]:
    """Runs episodes `episode_ids` [B] as one batch (at least `pad_to` worlds, so that
    batches share one compiled shape); yields one example per (episode, step)."""
    cfg = self.config
    real = len(episode_ids)
    # Padding with repeats of the last episode, dropped below, fills every device.
    size = max(real, pad_to)
    pad = size - real + (-size % self.backend.batch_multiple)
    episode_ids = np.concatenate([episode_ids, np.repeat(episode_ids[-1:], pad)])
    base = jax.random.key(cfg.seed)
    ep_keys = jax.vmap(lambda e: jax.random.fold_in(base, e))(jnp.asarray(episode_ids))
    state = self.backend.reset(jax.vmap(lambda k: jax.random.fold_in(k, 0))(ep_keys))
    image_keys = lambda i: jax.vmap(lambda k: jax.random.fold_in(k, 1_000_000 + i))(ep_keys)
    frame = self._render(*self.backend.geoms(state), ep_keys, image_keys(0))
    pos, quat = self.backend.pose(state)
    mask = np.asarray(state.object_mask)
    for step in range(cfg.data.pokes_per_episode):
      keys = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(k, step + 1)))(ep_keys)
      poke = jax.device_get(self._sample(frame, keys[:, 0]))
      skip = np.asarray(jax.vmap(jax.random.uniform)(keys[:, 1])) < cfg.data.no_poke_fraction
      state = self.backend.poke(state, jnp.asarray(poke['action']), skip)
      after = self._render(*self.backend.geoms(state), ep_keys, image_keys(step + 1))
      if cfg.render.noise_std > 0:  # A no-poke pair shows the very same image twice.
        after = keep_where(skip, frame, after)
      pos2, quat2 = self.backend.pose(state)
      ids, present, p0, q0 = self._compact(mask, pos, quat)
      _, _, p1, q1 = self._compact(mask, pos2, quat2)
      rgb0, rgb1 = np.asarray(frame.rgb), np.asarray(after.rgb)
      length_bin = np.where(skip, self.bins.no_poke, poke['length_bin'])
      for b, episode in enumerate(episode_ids[:real]):
        yield dict(
            image_before=rgb0[b], image_after=rgb1[b],
            location_bin=np.int32(poke['location_bin'][b]),
            angle_bin=np.int32(poke['angle_bin'][b]),
            length_bin=np.int32(length_bin[b]),
            no_poke=bool(skip[b]),
            poke=poke['action'][b].astype(np.float32),
            poke_pixel=poke['pixel'][b].astype(np.float32),
            object_pos_before=p0[b], object_pos_after=p1[b],
            object_quat_before=q0[b], object_quat_after=q1[b],
            object_id=ids[b], object_mask=present[b],
            episode_id=np.int64(episode), step=np.int32(step), pool=np.int32(self.world.pool))
      frame, pos, quat = after, pos2, quat2
