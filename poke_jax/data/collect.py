"""Random-poke data collection, as in the paper, on either physics backend.

Each episode is a fresh scene (`PokeWorld.reset`) followed by `pokes_per_episode` pokes,
each after-image being the next before-image. The poke point p is drawn uniformly among
the pixels that show an object (the rendered segmentation plays the Kinect point cloud's
part), p itself is where that pixel's ray meets the object, theta is uniform in
[0, 2 pi) and the length uniform in `sim.poke_length`.

*No poke* means "the scene already matches": a pair is labelled no-poke (length bin
`no_poke`) when no object of the after-image is `data.no_poke_distance` or more from where
it stood in the before-image, so that a planner learns to stop when its current image
matches the goal image within that distance, not only when the two are identical (a
simulated goal never is). Two kinds of pairs carry the label: a `data.no_poke_fraction`
of steps executes no poke and instead shows the same scene placed again with every object
shifted by less than `data.no_poke_distance` and turned by up to `data.no_poke_turn`, then
settled (or, where an object lies knocked over or the settled scene strays that far, the
very same image twice); and executed pokes that moved no object that far (the finger
missed or barely touched), whose images show no poke-sized change either.

A poke whose physics diverges (a non-finite or runaway state, `world.sound`: rare, an
object flung and then met by the finger) is undone: that step becomes one that executes no
poke, with the pair of the unpoked scene that such steps show.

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
from poke_jax.sim import batched
from poke_jax.sim import cpu_physics
from poke_jax.sim import mjx_impl
from poke_jax.sim import render as render_lib
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds

BACKENDS = ('mjx', 'mujoco')

# What `data.backend=auto` picks where the world runs on it: the MuJoCo C engine on the
# host's cores, the pairs rendered on the default device. Its datasets are deterministic
# (MJX's with MuJoCo Warp's kernels are not), and from cold caches it writes them faster
# end to end than MJX, GPUs included; MJX with Warp's kernels is faster on a GPU once
# Warp's kernel cache and JAX's compilation cache are warm (figures:
# experiments/results/generate_pipeline_h100.md, benchmarks.md, poker_gpu.md).
AUTO_BACKEND = 'mujoco'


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


def largest_shift(pos_a: np.ndarray, pos_b: np.ndarray, mask: np.ndarray) -> np.ndarray:
  """Per world [B], the largest distance on the table plane between the positions
  [B, N, 3] of a present object (mask [B, N]) in two states."""
  shift = np.linalg.norm(np.asarray(pos_b)[..., :2] - np.asarray(pos_a)[..., :2], axis=-1)
  return np.max(np.where(mask, shift, 0.0), axis=-1)


class StepCount:
  """Physics steps of a collector's calls: `stepped`, the world-steps its batches computed
  (MJX steps every world of a batch until the slowest rests; the C engine steps each world
  it runs, padding included), and `needed`, the steps the worlds that had work took
  (their `num_steps`). needed / stepped is the share of the physics that did work."""

  def __init__(self):
    self.stepped = self.needed = 0

  def add(self, num_steps, working, lockstep: bool) -> None:
    """One call's `num_steps` [B] (every world it stepped) and which worlds had work
    (`working` [B]); `lockstep`: every world stepped until the slowest was done."""
    num_steps = np.asarray(num_steps)
    self.stepped += int(num_steps.max(initial=0)) * len(num_steps) if lockstep else int(num_steps.sum())
    self.needed += int(num_steps[np.asarray(working)].sum())

  def share(self) -> float:
    return self.needed / max(self.stepped, 1)


def mjx_devices(impl: str) -> list:
  """The devices MJX's batches of worlds are sharded over: every local accelerator with the
  'jax' implementation; the first device with Warp's kernels, and on a CPU, whose devices
  are its cores for training's sake (`poke_jax/__init__.py`)."""
  several = impl == 'jax' and jax.default_backend() != 'cpu'
  return jax.local_devices() if several else jax.local_devices()[:1]


class _MjxBackend:
  """MJX on batches of worlds, sharded over `mjx_devices` (computation follows the sharding
  of the reset keys and the actions; batches are padded to a multiple of the device count
  by `Collector`). Scenes are set up by one jitted `place` (reset samples layouts for
  it), so that one settling program is compiled per pool."""

  def __init__(self, world):
    self.world = world
    self.fns = dict(batched.jitted(world), sound=jax.jit(world_lib.sound))
    devices = np.asarray(mjx_devices(world.impl))
    self.sharding = NamedSharding(Mesh(devices, ('worlds',)), P('worlds'))
    self.batch_multiple = devices.size
    self.steps = StepCount()

  def reset(self, keys):
    state = self.fns['reset'](jax.device_put(keys, self.sharding))
    self.steps.add(state.num_steps, np.ones(len(keys), bool), lockstep=True)
    return state

  def poke(self, state, actions, skip, place, xy, yaw):
    """`state` with the worlds not `skip` [B] poked by `actions` [B, 4] and the worlds
    `place` (some of `skip`) placed again at layouts xy [B, N, 2], yaw [B, N]: one loop of
    physics steps for both (`PokeWorld.poke_or_place_batch`)."""
    working = ~np.asarray(skip) | np.asarray(place)
    actions, idle, place, xy, yaw = jax.device_put(
        (actions, jnp.asarray(~working), jnp.asarray(place), jnp.asarray(xy), jnp.asarray(yaw)),
        self.sharding)
    new = self.fns['poke_or_place'](state, actions, place, xy, yaw)
    self.steps.add(new.num_steps, working, lockstep=True)
    return self.world.select(idle, state, new)

  def place(self, state, where, xy, yaw):
    """`state` with the worlds `where` [B] placed again at layouts xy [B, N, 2], yaw [B, N]."""
    xy, yaw = jax.device_put((jnp.asarray(xy), jnp.asarray(yaw)), self.sharding)
    placed = self.fns['place'](state.object_mask, xy, yaw)
    self.steps.add(placed.num_steps, where, lockstep=True)
    return self.select(where, placed, state)

  def select(self, cond, a, b):
    """Per world: `a` where cond [B] holds, else `b`."""
    return self.world.select(jax.device_put(jnp.asarray(cond), self.sharding), a, b)

  def qpos(self, state):
    return state.data.qpos

  def sound(self, state):
    return np.asarray(self.fns['sound'](state.data.qpos, state.data.qvel))

  def pose(self, state):
    return tuple(np.asarray(x) for x in self.fns['pose'](state))

  def geoms(self, state):
    return state.data.geom_xpos, state.data.geom_xmat


class _CpuBackend:
  """The C engine; pokes and placements run only for the worlds that need them."""
  batch_multiple = 1

  def __init__(self, world, num_threads):
    self.physics = cpu_physics.CpuPhysics(world, num_threads or None)
    self.steps = StepCount()

  def reset(self, keys):
    state = self.physics.reset(keys)
    self.steps.add(state.num_steps, np.ones(len(keys), bool), lockstep=False)
    return state

  def _update(self, state, where, fn):
    """`state` with worlds `where` replaced by fn(sub-state of those worlds, their
    indices). The sub-batch is padded (with repeats) to a multiple of a sixteenth of the
    batch, so that the few jitted helpers it passes through compile for at most 16 sizes,
    not for every count."""
    idx = np.nonzero(where)[0]
    qpos, qvel = state.qpos.copy(), state.qvel.copy()
    steps = state.num_steps.copy()
    if len(idx):
      step = -(-len(where) // 16)
      padded = np.concatenate([idx, np.repeat(idx[-1:], -len(idx) % step)])
      sub = cpu_physics.CpuState(state.qpos[padded], state.qvel[padded],
                                 state.object_mask[padded], state.num_steps[padded])
      new = fn(sub, padded)
      n = len(idx)
      self.steps.add(new.num_steps, np.arange(len(padded)) < n, lockstep=False)
      qpos[idx], qvel[idx], steps[idx] = new.qpos[:n], new.qvel[:n], new.num_steps[:n]
    return cpu_physics.CpuState(qpos, qvel, state.object_mask, steps)

  def poke(self, state, actions, skip, place, xy, yaw):
    """`_MjxBackend.poke`: the pokes, then the placements."""
    actions = np.asarray(actions)
    new = self._update(state, ~np.asarray(skip),
                       lambda sub, idx: self.physics.poke(sub, actions[idx]))
    return self.place(new, place, xy, yaw) if np.any(place) else new

  def place(self, state, where, xy, yaw):
    xy, yaw = np.asarray(xy), np.asarray(yaw)
    return self._update(state, np.asarray(where), lambda sub, idx: self.physics.place(
        sub.object_mask, xy[idx], yaw[idx]))

  def select(self, cond, a, b):
    qpos, qvel, steps = world_lib.where(~np.asarray(cond), (b.qpos, b.qvel, b.num_steps),
                                   (a.qpos, a.qvel, a.num_steps))
    return cpu_physics.CpuState(qpos, qvel, a.object_mask, steps)

  def qpos(self, state):
    return state.qpos

  def sound(self, state):
    return np.asarray(world_lib.sound(state.qpos, state.qvel))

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
    impl = mjx_impl.resolve_impl(config.data.mjx_impl) if backend == 'mjx' else 'jax'
    self.world = worlds.make(config.sim, config.render, pool, impl)
    self.bins = labels.Bins.from_config(config)
    self.backend = (_MjxBackend(self.world) if backend == 'mjx'
                    else _CpuBackend(self.world, config.data.num_threads))
    library = tuple(scene.object_library(scene.assets_path(config.sim)))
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

    d = config.data
    self._render = jax.jit(render, compiler_options=render_lib.COMPILER_OPTIONS)
    self._sample = jax.jit(sample)
    self._jitter = jax.jit(jax.vmap(lambda qpos, key: world.jittered_layout(
        qpos, key, d.no_poke_distance, d.no_poke_turn)))
    self.diverged = 0   # Pokes undone because their physics diverged, over all batches.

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
    batches share one compiled shape); yields one example per (episode, step): the rows
    of `steps`' columns."""
    for columns in self.steps_of(episode_ids, pad_to):
      for b in range(len(columns['episode_id'])):
        yield {k: v[b] for k, v in columns.items()}

  def steps_of(self, episode_ids: np.ndarray,
               pad_to: int = 0) -> Iterator[dict[str, np.ndarray]]:
    """`episodes`' examples step by step, as columns: for each step, every feature's
    array over the batch's episodes [B, ...], in the order of `episode_ids` (the
    dataset's writer takes them as they are, with no example made one by one)."""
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
    tolerance = cfg.data.no_poke_distance
    for step in range(cfg.data.pokes_per_episode):
      keys = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(k, step + 1), 3))(ep_keys)
      poke = jax.device_get(self._sample(frame, keys[:, 0]))
      skip = np.asarray(jax.vmap(jax.random.uniform)(keys[:, 1])) < cfg.data.no_poke_fraction
      # A step without a poke shows the scene placed again nearby (`jittered_layout`), in
      # the same loop of physics steps as the other worlds' pokes.
      xy, yaw, upright = jax.device_get(self._jitter(self.backend.qpos(state), keys[:, 2]))
      placeable = upright & (tolerance > 0)
      want = skip & placeable
      new = self.backend.poke(state, jnp.asarray(poke['action']), skip, want, xy, yaw)
      # A poke whose physics diverged (`world.sound`; rare: an object flung, then met by the
      # finger) is undone, and its step becomes one that executes no poke.
      diverged = ~skip & ~self.backend.sound(new)
      if diverged.any():
        new = self.backend.select(diverged, state, new)
        skip = skip | diverged
        self.diverged += int(diverged[:real].sum())
        again = diverged & placeable
        if again.any():
          new = self.backend.place(new, again, xy, yaw)
          want = want | again
      unchanged = skip.copy()      # Pairs that show the very same scene twice.
      if want.any():
        # A placed scene that strays as far as a poke moves objects shows the scene unmoved.
        ok = want & (largest_shift(pos, self.backend.pose(new)[0], mask) < tolerance)
        new = self.backend.select(want & ~ok, state, new)
        unchanged &= ~ok
      state = new
      after = self._render(*self.backend.geoms(state), ep_keys, image_keys(step + 1))
      if cfg.render.noise_std > 0:  # A pair of the same scene shows the very same image twice.
        after = world_lib.where(unchanged, frame, after)
      pos2, quat2 = self.backend.pose(state)
      ids, present, p0, q0 = self._compact(mask, pos, quat)
      _, _, p1, q1 = self._compact(mask, pos2, quat2)
      rgb0, rgb1 = np.asarray(frame.rgb), np.asarray(after.rgb)
      no_poke = skip | (largest_shift(pos, pos2, mask) < tolerance)
      length_bin = np.where(no_poke, self.bins.no_poke, poke['length_bin'])
      n = real
      yield dict(
          image_before=rgb0[:n], image_after=rgb1[:n],
          location_bin=np.asarray(poke['location_bin'][:n], np.int32),
          angle_bin=np.asarray(poke['angle_bin'][:n], np.int32),
          length_bin=np.asarray(length_bin[:n], np.int32),
          no_poke=np.asarray(no_poke[:n], bool),
          executed=~np.asarray(skip[:n], bool),
          poke=np.asarray(poke['action'][:n], np.float32),
          poke_pixel=np.asarray(poke['pixel'][:n], np.float32),
          object_pos_before=p0[:n], object_pos_after=p1[:n],
          object_quat_before=q0[:n], object_quat_after=q1[:n],
          object_id=ids[:n], object_mask=present[:n],
          episode_id=np.asarray(episode_ids[:n], np.int64),
          step=np.full(n, step, np.int32), pool=np.full(n, self.world.pool, np.int32))
      frame, pos, quat = after, pos2, quat2
