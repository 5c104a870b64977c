"""The poking world as pure functions: `reset(key)`, `poke(state, action)`, `render(state)`.

Shaped like mujoco_playground's environments: a `PokeWorld` holds the static scene (the
compiled MjModel and its MJX copy, object slots, renderer) and its methods are pure
functions of pytrees, so `jax.jit(jax.vmap(world.poke))` runs a batch of worlds. The
physics itself is written for batches (`reset_batch`, `place_batch`, `poke_batch`: each
world steps until its objects rest, then waits for the others), which also runs MJX's
Warp implementation on GPUs; the per-world functions are those for a batch of one.

A poke action is the paper's (p, theta, l) as a float vector [x, y, theta, length] in
world units (metres, radians) on the table plane. The finger is lowered at
p1 = p - l/2 (cos theta, sin theta), moved in a straight line to p2 = p + l/2 (...) at a
fixed height, lifted, retracted out of the camera's view, and the world is simulated until
every object is at rest (or a step cap is reached). Where p1 lies on an object the finger
comes down on it and physics decides what happens, as it would for a real finger.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from poke_jax.sim import mjx_impl
from poke_jax.sim import render as render_lib
from poke_jax.sim import rotations
from poke_jax.sim import scene

GRAVITY = 9.81


@struct.dataclass
class State:
  """A batchable world state."""
  data: mjx.Data
  object_mask: jax.Array  # [N] bool: object slot i stands in the arena.
  num_steps: jax.Array    # [] int32 physics steps taken by the last reset or poke.


def poke_endpoints(action: jax.Array) -> tuple[jax.Array, jax.Array]:
  """The finger's start and end points p1, p2 ([2] each) of a poke [x, y, theta, length]."""
  p, theta, length = action[:2], action[2], action[3]
  u = jnp.stack([jnp.cos(theta), jnp.sin(theta)])
  return p - 0.5 * length * u, p + 0.5 * length * u


def finger_targets(sim: ml_collections.ConfigDict, p1: jax.Array, p2: jax.Array) -> jax.Array:
  """The finger servo targets [T, 3] of a poke, one per physics step: descend at p1 from
  the hover height to the poke height, push in a straight line to p2, lift."""
  n_down, n_push, n_up = sim.descend_steps, sim.push_steps, sim.lift_steps
  hover, low = sim.hover_height, sim.poke_height
  t = jnp.arange(n_down + n_push + n_up)
  s_down = jnp.clip((t + 1) / n_down, 0, 1)
  s_push = jnp.clip((t + 1 - n_down) / n_push, 0, 1)
  s_up = jnp.clip((t + 1 - n_down - n_push) / n_up, 0, 1)
  z = jnp.where(t < n_down, hover + (low - hover) * s_down,
                jnp.where(t < n_down + n_push, low, low + (hover - low) * s_up))
  xy = p1 + (p2 - p1) * s_push[:, None]
  return jnp.concatenate([xy, z[:, None]], -1)


def centre_of_mass(origin, quat, offset, xp=np):
  """World positions [..., 3] of body-frame points `offset` [..., 3] of bodies at `origin`
  turned by wxyz `quat` (numpy or, with `xp=jnp`, JAX arrays)."""
  w, v = quat[..., :1], quat[..., 1:]
  t = 2 * xp.cross(v, offset)
  return origin + offset + w * t + xp.cross(v, t)


# The fields of MJX's `Data` that a step reads (MuJoCo's integration state,
# mjSTATE_INTEGRATION): a step recomputes every other field from them. Holding a finished
# world of a batch means holding these; its other fields may then be those of a step from
# its held state, which `PokeWorld`'s loops recompute (`mjx.kinematics`) where they end.
# MuJoCo Warp's sleeping islands would add state of their own; `PokeWorld` checks that its
# model leaves sleeping off.
STATE_FIELDS = ('time', 'qpos', 'qvel', 'act', 'history', 'qacc_warmstart', 'plugin_state',
                'ctrl', 'qfrc_applied', 'xfrc_applied', 'eq_active', 'mocap_pos',
                'mocap_quat', 'userdata')
# The fields that `PokeWorld._pin` sets.
PIN_FIELDS = ('qpos', 'qvel', 'ctrl', 'xfrc_applied')


def where_fields(cond, a, b, fields):
  """`b` with its `fields` (names of an MJX `Data`'s fields) taken from `a` where `cond`
  [B] holds, world by world: selecting only what a change touches, instead of the whole
  `Data` (tens of kilobytes a world with Warp's buffers), reads and writes a small fraction
  of the memory each physics step."""
  return b.replace(**{f: where(cond, getattr(a, f), getattr(b, f)) for f in fields})


# MuJoCo's bound on a sound position or velocity (mjMAXVAL): its own checks call a state
# beyond it, or non-finite, diverged.
MAX_VALUE = 1e10


def sound(qpos, qvel):
  """Per world of a batch [...]: whether its physics state (qpos [..., nq], qvel [..., nv])
  is finite and within MuJoCo's bound `MAX_VALUE`, the test that MuJoCo's C engine applies
  to positions and velocities (and accelerations, whose blow-up reaches the velocities a
  step later) before it resets a diverged world. MJX's single-precision step can turn a
  violent state (an object flung off the table and met by the descending finger)
  non-finite; the C engine runs without its automatic reset (`CpuPhysics`), so that both
  backends leave a diverged world for this test to find. numpy states give numpy."""
  xp = np if isinstance(qpos, np.ndarray) else jnp
  ok = lambda x: (xp.isfinite(x) & (xp.abs(x) <= MAX_VALUE)).all(-1)
  return ok(qpos) & ok(qvel)


def where(cond, a, b, whole=None):
  """`a` where `cond` holds, else `b`, leaf by leaf of two pytrees of one structure: the one
  way finished worlds are frozen while others go on. `cond`'s dims lead every leaf's (a
  batch's [B], or [] for one world); numpy leaves give numpy. Leaves that `whole` (a
  pytree of bools like `a`) marks carry no world axis (buffers MuJoCo Warp shares across
  a batch's worlds) and are taken from `a` as they are."""
  xp = np if isinstance(jax.tree_util.tree_leaves(a)[0], np.ndarray) else jnp
  cond = xp.asarray(cond)
  def pick(keep_a, x, y):
    if keep_a:
      return x
    return xp.where(cond.reshape(cond.shape + (1,) * (x.ndim - cond.ndim)), x, y)
  if whole is None:
    whole = jax.tree_util.tree_map(lambda _: False, a)
  return jax.tree_util.tree_map(pick, whole, a, b)


def num_pools(sim: ml_collections.ConfigDict) -> int:
  """How many object pools (compiled worlds) `sim.objects` splits into."""
  names = scene.resolve_objects(sim.objects, scene.assets_path(sim))
  return len(scene.object_pools(names, sim.pool_size))


class PokeWorld:
  """A compiled arena with a pool of objects, and the pure functions that act on it."""

  POKE = 'finger'   # How a poke acts: the finger's stroke ('force': `plane.PlaneWorld`).

  def __init__(self, sim: ml_collections.ConfigDict, render: ml_collections.ConfigDict,
               pool: int = 0, impl: str = 'jax'):
    """Compiles the world holding object pool `pool` of `sim.objects` (see `num_pools`).

    `impl` is MJX's implementation: 'jax' (any device; the per-world functions work under
    `vmap`) or 'warp' (MuJoCo Warp kernels, much faster on NVIDIA GPUs; needs the
    `warp-lang` package and runs the *_batch functions only). See `mjx_impl.resolve_impl`.
    """
    if impl not in mjx_impl.IMPLS:
      raise ValueError(f'unknown MJX implementation {impl!r}: choose one of {mjx_impl.IMPLS}')
    self.config = sim
    self.impl = impl
    pools = scene.object_pools(
        scene.resolve_objects(sim.objects, scene.assets_path(sim)), sim.pool_size)
    if not 0 <= pool < len(pools):
      raise ValueError(f'object pool {pool} does not exist: {sim.objects!r} with pool_size='
                       f'{sim.pool_size} has pools 0..{len(pools) - 1}')
    self.pool = pool
    self.object_names = pools[pool]
    self.num_slots = len(self.object_names)
    if not 1 <= sim.min_objects <= sim.num_objects:
      raise ValueError(f'sim.min_objects={sim.min_objects} and sim.num_objects='
                       f'{sim.num_objects} must satisfy 1 <= min_objects <= num_objects')
    if sim.num_objects > self.num_slots:
      raise ValueError(f'sim.num_objects={sim.num_objects} exceeds the {self.num_slots} '
                       f'objects of pool {pool} ({", ".join(self.object_names)})')
    self.mj_model = scene.build_model(self.object_names, scene.assets_path(sim),
                                      sim.max_geom_pairs)
    m = self.mj_model
    if m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP:
      raise ValueError('the arena enables sleeping islands, whose state `STATE_FIELDS` '
                       'does not hold: remove the sleep flag from its <option>')
    self.mjx_model = mjx_impl.put_model(m, impl)
    self.steps_per_check = sim.get('steps_per_check', 1)
    if self.steps_per_check < 1:
      raise ValueError(f'sim.steps_per_check={self.steps_per_check} must be at least 1')
    # MJX's step over a batch, jitted: the settling and poke loops share its trace (seconds
    # of tracing each) wherever their batches have one shape.
    self._step_batch = jax.jit(self._batch_fn(mjx.step))
    self.body_ids = np.array([m.body(f'obj{i}/{n}').id for i, n in enumerate(self.object_names)])
    self._bind_joints(m)
    self.object_mass = m.body_subtreemass[self.body_ids].astype(np.float32)
    # The centre of mass in the body frame: object positions are these points, which a
    # rolling ball's body origin (on its surface) is not.
    self.com_offset = m.body_ipos[self.body_ids].astype(np.float32)
    geom_object = np.full(m.ngeom, -1, np.int32)
    radius = np.zeros(self.num_slots, np.float32)
    for i, b in enumerate(self.body_ids):
      geoms = np.nonzero(m.geom_bodyid == b)[0]
      geom_object[geoms] = i
      radius[i] = max(np.linalg.norm(m.geom_pos[g, :2]) + m.geom_rbound[g] for g in geoms)
    # Footprint radius about the body origin: the bounding-sphere bound, good for spacing.
    self.object_radius = radius
    self.geom_object = geom_object
    self.park_qpos = np.stack([scene.park_position(i) for i in range(self.num_slots)])
    make_renderer = lambda groups: render_lib.Renderer(
        m, render.camera, render.height, render.width, groups=groups,
        shadows=render.shadows, noise_std=render.noise_std, geom_object=geom_object)
    self.renderer = make_renderer((0, 1, 4))
    # Without the finger (group 4): for images at rest, where it is parked out of view.
    self.scene_renderer = make_renderer((0, 1))
    self.randomization = render_lib.RandomizationConfig(**render.randomization.to_dict())

  def _bind_joints(self, m) -> None:
    """Addresses of the objects' free joints and of the finger's joints in model `m`."""
    joints = [m.joint(f'obj{i}/joint').id for i in range(self.num_slots)]
    self.qpos_adr = m.jnt_qposadr[joints]
    self.dof_adr = m.jnt_dofadr[joints]
    self.finger_qpos = m.jnt_qposadr[[m.joint(f'finger_{a}').id for a in 'xyz']]
    self.finger_dof = m.jnt_dofadr[[m.joint(f'finger_{a}').id for a in 'xyz']]
    self.finger_radius = float(m.geom_size[m.geom('finger_tip').id][0])   # The capsule's.

  # ---- state helpers -------------------------------------------------------------------

  def object_pose(self, state: State) -> tuple[jax.Array, jax.Array]:
    """Centres of mass [N, 3] and wxyz quaternions [N, 4] of all slots of one world."""
    return self.pose_from_qpos(state.data.qpos)

  def pose_from_qpos(self, qpos: jax.Array) -> tuple[jax.Array, jax.Array]:
    """`object_pose` from one world's qpos [nq]."""
    idx = self.qpos_adr[:, None]
    quat = qpos[idx + 3 + np.arange(4)]
    return centre_of_mass(qpos[idx + np.arange(3)], quat, self.com_offset, jnp), quat

  def jittered_layout(self, qpos: jax.Array, key: jax.Array, radius: float, turn: float):
    """A layout (xy [N, 2], yaw [N], as `place` takes) of one world's scene at qpos [nq]
    with every object shifted by up to `radius` metres (uniform in the disc) and turned by
    up to `turn` radians, and whether the scene allows it: every object stands upright
    (a knocked-over object would be placed upright again, which is no small change)."""
    idx = self.qpos_adr[:, None]
    xy, quat = qpos[idx + np.arange(2)], qpos[idx + 3 + np.arange(4)]
    k_r, k_phi, k_turn = jax.random.split(key, 3)
    r = radius * jnp.sqrt(jax.random.uniform(k_r, (self.num_slots,)))
    phi = jax.random.uniform(k_phi, (self.num_slots,), maxval=2 * jnp.pi)
    shift = r[:, None] * jnp.stack([jnp.cos(phi), jnp.sin(phi)], -1)
    dyaw = jax.random.uniform(k_turn, (self.num_slots,), minval=-turn, maxval=turn)
    x, y = quat[:, 1], quat[:, 2]
    up = 1 - 2 * (x * x + y * y)         # World z of each body's z-axis.
    return xy + shift, rotations.yaw_from_quat(quat) + dyaw, jnp.all(up > np.cos(np.radians(10)))

  def _pinned(self, qpos, qvel, xfrc, mask, finger_xyz):
    """One world's qpos, qvel and xfrc_applied with the finger at `finger_xyz` at rest and
    parked objects held at their spots (lifted against gravity)."""
    idx = self.qpos_adr[:, None] + np.arange(7)
    parked = jnp.concatenate([jnp.asarray(self.park_qpos), jnp.tile(jnp.array([1.0, 0, 0, 0]),
                                                                   (self.num_slots, 1))], -1)
    qpos = qpos.at[idx].set(jnp.where(mask[:, None], qpos[idx], parked.astype(qpos.dtype)))
    qpos = qpos.at[self.finger_qpos].set(finger_xyz)
    dof = self.dof_adr[:, None] + np.arange(6)
    qvel = qvel.at[dof].set(jnp.where(mask[:, None], qvel[dof], 0.0))
    qvel = qvel.at[self.finger_dof].set(0.0)
    lift = jnp.where(mask, 0.0, self.object_mass * GRAVITY)
    return qpos, qvel, xfrc.at[self.body_ids, 2].set(lift)

  def _pin(self, data: mjx.Data, mask: jax.Array, finger_xyz: jax.Array) -> mjx.Data:
    """A batch of worlds (mask [B, N], finger_xyz [B, 3]) pinned as `_pinned` says."""
    qpos, qvel, xfrc = jax.vmap(self._pinned)(data.qpos, data.qvel, data.xfrc_applied, mask,
                                              finger_xyz)
    return data.replace(qpos=qpos, qvel=qvel, ctrl=finger_xyz.astype(data.ctrl.dtype),
                        xfrc_applied=xfrc)

  def _moving(self, qvel: jax.Array, mask: jax.Array) -> jax.Array:
    """Whether any present object of one world moves faster than the rest thresholds."""
    v = qvel[self.dof_adr[:, None] + np.arange(6)]
    moving = (jnp.linalg.norm(v[:, :3], axis=-1) > self.config.rest_speed) | (
        jnp.linalg.norm(v[:, 3:], axis=-1) > self.config.rest_angular_speed)
    return jnp.any(moving & mask)

  def at_rest(self, state: State) -> jax.Array:
    """Whether every present object of one world (an unbatched state) is at rest."""
    return ~self._moving(state.data.qvel, state.object_mask)

  def _settling(self, data: mjx.Data, mask: jax.Array, steps: jax.Array) -> jax.Array:
    """Per world [B]: whether settling goes on after `steps` [B] settle steps: fewer than
    `min_settle_steps`, or objects still moving and fewer than `settle_steps`."""
    cfg = self.config
    return (steps < cfg.min_settle_steps) | (
        (steps < cfg.settle_steps) & jax.vmap(self._moving)(data.qvel, mask))

  # ---- batches of worlds -------------------------------------------------------------
  # The physics runs on batches: each world steps while it is busy and then stays frozen,
  # which is what `vmap` of a per-world while_loop does, written out so that MJX's Warp
  # implementation (whose contact buffers are shared by all worlds of a batch) runs too.

  def _shared(self, data: mjx.Data):
    """Per leaf of a batch's data: whether all its worlds share it (`mjx_impl.shared_leaves`)."""
    return mjx_impl.shared_leaves(data, self.impl)

  def _where(self, cond: jax.Array, new: mjx.Data, old: mjx.Data) -> mjx.Data:
    """Per world: `new` where cond [B] holds, else `old` (shared buffers: `new`)."""
    return where(cond, new, old, self._shared(new))

  def _batch_fn(self, fn):
    """`fn(model, data)` of MJX applied to a batch of worlds (Warp's kernels take the batch
    as it is; the JAX implementation is vmapped)."""
    if self.impl == 'warp':
      return lambda data: fn(self.mjx_model, data)
    return lambda data: jax.vmap(fn, (None, 0))(self.mjx_model, data)

  def _batch_data(self, qpos: jax.Array) -> mjx.Data:
    """Fresh data of a batch of worlds at positions qpos [B, nq]."""
    return mjx_impl.batch_data(self.mj_model, self.mjx_model, self.impl, qpos,
                               self.config.warp_contacts, self.config.warp_constraints)

  def _simulate(self, data: mjx.Data, busy, drive) -> tuple[mjx.Data, jax.Array]:
    """Steps each world of a batch while `busy(data, steps)` [B] holds; `drive(data, steps)`
    sets the controls before each step. Returns the data and the steps [B] each took."""
    step = self._step_batch
    # A batch of one stops when its world does (and under an outer vmap, JAX's while-loop
    # batching holds finished worlds itself): no select of its state, a check every step.
    hold = data.qpos.shape[0] > 1
    # Each check whether a world is busy waits for the device (a GPU idles while the host
    # launches the next step's kernels): a batch checks every `sim.steps_per_check` steps,
    # its finished worlds held meanwhile, which changes no world's physics, at the cost of
    # up to that many steps less one after its last world is done.
    per_check = self.steps_per_check if hold else 1

    def one_step(carry):
      d, steps, active = carry
      stepped = step(drive(d, steps))
      # A finished world keeps its state (`STATE_FIELDS`); its other fields are those of
      # a step from it, recomputed where the loop ends (`_kinematics`).
      d = where_fields(active, stepped, d, STATE_FIELDS) if hold else stepped
      steps = steps + active.astype(steps.dtype)
      return d, steps, busy(d, steps)

    def body(carry):
      if per_check == 1:
        return one_step(carry)
      return jax.lax.fori_loop(0, per_check, lambda _, c: one_step(c), carry)

    steps = jnp.zeros(data.qpos.shape[0], jnp.int32)
    data, steps, _ = jax.lax.while_loop(lambda c: jnp.any(c[2]), body,
                                        (data, steps, busy(data, steps)))
    return data, steps

  def _retracted(self, batch: int) -> jax.Array:
    """The finger's parking spot for each of `batch` worlds, [B, 3]."""
    return jnp.broadcast_to(jnp.asarray(self.config.retract, jnp.float32), (batch, 3))

  def _kinematics(self, data: mjx.Data) -> mjx.Data:
    return self._batch_fn(mjx.kinematics)(data)

  def _placed_data(self, mask: jax.Array, xy: jax.Array, yaw: jax.Array) -> mjx.Data:
    """Fresh data of a batch of scenes before settling (`initial_qpos`), pinned with the
    finger retracted."""
    data = self._batch_data(jax.vmap(self.initial_qpos)(mask, xy, yaw))
    return self._pin(data, mask, self._retracted(mask.shape[0]))

  def place_batch(self, mask: jax.Array, xy: jax.Array, yaw: jax.Array) -> State:
    """`place` for a batch: mask [B, N], xy [B, N, 2], yaw [B, N]."""
    data = self._placed_data(mask, xy, yaw)
    data, steps = self._simulate(data, lambda d, i: self._settling(d, mask, i),
                                 lambda d, i: d)
    return State(data=self._kinematics(data), object_mask=mask, num_steps=steps)

  def reset_batch(self, keys: jax.Array) -> State:
    """`reset` for keys [B]."""
    return self.place_batch(*jax.vmap(self.sample_scene)(keys))

  def poke_batch(self, state: State, action: jax.Array) -> State:
    """`poke` for a batch: state of B worlds, actions [B, 4].

    One loop of physics steps runs the finger's schedule, then (the finger pinned out of
    view) the settling: one `mjx.step` in the compiled program instead of two, which halves
    the poke's compile time.
    """
    data, busy, drive = self._poke_program(state, action)
    data, steps = self._simulate(data, busy, drive)
    return State(data=self._kinematics(data), object_mask=state.object_mask, num_steps=steps)

  def poke_or_place_batch(self, state: State, action: jax.Array, place: jax.Array,
                          xy: jax.Array, yaw: jax.Array) -> State:
    """Per world of a batch: `poke_batch`'s poke `action` [B, 4] where place [B] is False,
    else `place_batch`'s scene of the world's objects placed again at xy [B, N, 2], yaw
    [B, N], both in one loop of physics steps.

    Data collection shows a share of its steps without a poke, each a scene placed again
    and settled: run beside the pokes, that settling costs a batch no steps of its own,
    where a `place_batch` after `poke_batch` steps the whole batch again until its slowest
    placed world rests. Each world's physics is that of the separate call's."""
    mask = state.object_mask
    data, busy, drive = self._poke_program(state, action, poking=~place)
    data = self._where(place, self._placed_data(mask, xy, yaw), data)
    settle = lambda d, i: jnp.where(place, self._settling(d, mask, i), busy(d, i))
    data, steps = self._simulate(data, settle, drive)
    return State(data=self._kinematics(data), object_mask=mask, num_steps=steps)

  def _poke_program(self, state: State, action: jax.Array, poking: jax.Array | None = None):
    """A batch's poke as `_simulate` runs it: (initial data, busy, drive). Worlds not
    `poking` [B] (None: every world pokes) are driven by nothing: their finger stays where
    `_pin` put it."""
    cfg = self.config
    mask = state.object_mask
    p1, p2 = jax.vmap(poke_endpoints)(action)
    targets = jax.vmap(lambda a, b: finger_targets(cfg, a, b))(p1, p2)   # [B, T, 3]
    n = targets.shape[1]
    batch = action.shape[0]
    hover = jnp.concatenate([p1, jnp.full((batch, 1), cfg.hover_height, p1.dtype)], -1)
    retract = self._retracted(batch)
    data = self._pin(state.data, mask, hover)
    driven = (lambda x: x) if poking is None else (lambda x: x & poking)

    def busy(d, i):
      # At least one step after the finger is pinned out of view at i == n.
      return (i <= n) | self._settling(d, mask, i - n)

    def drive(d, i):
      d = where_fields(driven(i == n), self._pin(d, mask, retract), d, PIN_FIELDS)
      target = jnp.take_along_axis(targets, jnp.minimum(i, n - 1)[:, None, None], 1)[:, 0]
      return d.replace(ctrl=jnp.where(driven(i < n)[:, None], target.astype(d.ctrl.dtype),
                                      d.ctrl))

    return data, busy, drive

  def per_world(self, states: State) -> State:
    """A batch's states without what MJX's implementation keeps beside the public fields
    (`Data._impl`: with Warp's kernels, the contact buffers that a batch's worlds share), so
    that a per-world function that reads positions (a planner, `object_pose`) maps over the
    batch with `vmap`, for either implementation. The JAX kernels' states are unchanged."""
    if self.impl == 'jax':
      return states
    return states.replace(data=states.data.replace(_impl=None))

  def render_batch(self, states: State) -> render_lib.Frame:
    """`render` of every world of a batch (either implementation)."""
    return jax.vmap(self.renderer)(states.data.geom_xpos, states.data.geom_xmat)

  def select(self, cond: jax.Array, a: State, b: State) -> State:
    """Per world of a batch: `a` where cond [B] holds, else `b`."""
    return where(cond, a, b, State(data=self._shared(a.data), object_mask=False,
                                   num_steps=False))

  def _one(self, batch_fn, *args):
    """A batch function applied to one world (unbatched arguments and result)."""
    if self.impl != 'jax':
      raise ValueError(f"PokeWorld's per-world functions need impl='jax' (this world has "
                       f"impl={self.impl!r}); use the *_batch functions")
    out = batch_fn(*jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], args))
    return jax.tree_util.tree_map(lambda x: x[0], out)

  # ---- the three pure functions ------------------------------------------------------

  def sample_scene(self, key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Random scene layout: which slots stand (mask [N]), where (xy [N, 2]), heading [N].

    min_objects..num_objects random objects of the pool, at random spots that keep clear
    of the walls and of each other; shared by both physics backends.
    """
    cfg = self.config
    k_num, k_order, k_yaw, k_xy = jax.random.split(key, 4)
    num = jax.random.randint(k_num, (), cfg.min_objects, cfg.num_objects + 1)
    rank = jnp.argsort(jax.random.permutation(k_order, self.num_slots))
    mask = rank < num
    # Sequential rejection sampling: each present object takes the first of a few
    # candidate spots that keeps clear of the objects placed before it.
    xy = jnp.zeros((self.num_slots, 2))
    placed = jnp.zeros(self.num_slots, bool)
    radius = jnp.asarray(self.object_radius)
    for i, k in enumerate(jax.random.split(k_xy, self.num_slots)):
      limit = cfg.arena_half - self.object_radius[i] - cfg.spawn_margin
      cand = jax.random.uniform(k, (cfg.spawn_candidates, 2), minval=-limit, maxval=limit)
      gap = jnp.linalg.norm(cand[:, None] - xy[None], axis=-1) - radius[i] - radius
      ok = jnp.all((gap > cfg.spawn_margin) | ~placed[None], axis=-1)
      xy = xy.at[i].set(cand[jnp.argmax(ok)])
      placed = placed.at[i].set(mask[i])
    yaw = jax.random.uniform(k_yaw, (self.num_slots,), minval=-jnp.pi, maxval=jnp.pi)
    return mask, xy, yaw

  def reset(self, key: jax.Array) -> State:
    """A new scene (see `sample_scene`), settled until at rest."""
    return self._one(self.reset_batch, key)

  def initial_qpos(self, mask: jax.Array, xy: jax.Array, yaw: jax.Array) -> jax.Array:
    """qpos [nq] of a scene before settling: objects 1 mm above the table."""
    quat = jnp.stack([jnp.cos(yaw / 2), 0 * yaw, 0 * yaw, jnp.sin(yaw / 2)], -1)
    pose = jnp.concatenate([xy, jnp.full((self.num_slots, 1), 1e-3), quat], -1)
    return jnp.asarray(self.mj_model.qpos0).at[self.qpos_adr[:, None] + np.arange(7)].set(pose)

  def place(self, mask: jax.Array, xy: jax.Array, yaw: jax.Array) -> State:
    """A scene with object slots `mask` [N] standing at `xy` [N, 2] with headings `yaw` [N].

    Objects are dropped from 1 mm and simulated until at rest; absent slots are parked.
    """
    return self._one(self.place_batch, mask, xy, yaw)

  def poke(self, state: State, action: jax.Array) -> State:
    """Executes one poke [x, y, theta, length] and simulates until objects are at rest."""
    return self._one(self.poke_batch, state, action)

  def render_params(self) -> render_lib.RenderParams:
    return self.renderer.default_params()

  def randomized_render_params(self, key: jax.Array) -> render_lib.RenderParams | None:
    """Domain-randomized render parameters; None (the renderer's defaults, on its fast
    path) unless `render.randomization` is set."""
    if self.randomization == render_lib.RandomizationConfig():
      return None
    return render_lib.randomize_params(self.render_params(), key, self.randomization)

  def render(self, state: State, params: render_lib.RenderParams | None = None,
             key: jax.Array | None = None) -> render_lib.Frame:
    """Renders the Kinect view: RGB uint8 [H, W, 3], depth, geom and object ids."""
    return self.renderer(state.data.geom_xpos, state.data.geom_xmat, params, key)
