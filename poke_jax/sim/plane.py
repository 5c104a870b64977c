"""The 2-D study's world: rectangles on a plane, poked by a force applied at a point.

The paper tests whether the forward model regularizes the inverse model in a simulation
of "a red rectangular object ... poked by small forces", free to translate and rotate.
`PlaneWorld` is that world behind `PokeWorld`'s interface, so that the same data
collection, model, training, planning and evaluation code runs on it, selected by
`sim.world='plane'` (the `sim2d` config variant):

- the scene is `assets/plane/arena.xml`: no gravity, no contacts, a camera straight down;
- each object carries planar joints (slide x, slide y, turn about z; qpos and qvel
  [x, y, yaw] per slot) whose damping is the plane's friction and whose ranges keep it in
  view (`assets/plane/objects/rectangle.xml`);
- a poke [x, y, theta, length] pushes the object at p (the first whose footprint lies
  within `sim.poke_reach` of p, as a fingertip of that radius would touch it; a poke
  further from every object does nothing) with a constant force along theta, applied at
  the footprint's point nearest p (its torque about the centre of mass taken at the
  poke's start) for
  `sim.push_steps` physics steps, then the world runs until the object rests. The force's
  impulse is `length` times the slide damping, so that a poke at the centre of mass moves
  the object `length` metres (away from the ranges' ends): a poke's length keeps its
  meaning, its units and its label bins;
- every object of the pool stands in every scene (nothing is parked).

It runs on MJX alone (`data.backend=mjx`, either implementation); the C-engine backend is
the arena's.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from poke_jax.sim import world as world_lib


class PlaneWorld(world_lib.PokeWorld):
  """A compiled plane with a pool of planar objects, and the pure functions that act on it."""

  POKE = 'force'

  def __init__(self, sim, render, pool: int = 0, impl: str = 'jax'):
    super().__init__(sim, render, pool, impl)
    if not sim.min_objects == sim.num_objects == self.num_slots:
      raise ValueError(
          f'the plane world stands every object of its pool in every scene: set '
          f'sim.min_objects = sim.num_objects = {self.num_slots} (its pool: '
          f'{", ".join(self.object_names)}; got {sim.min_objects} and {sim.num_objects})')
    m = self.mj_model
    boxes = []
    for i, b in enumerate(self.body_ids):
      geoms = np.nonzero(m.geom_bodyid == b)[0]
      if len(geoms) != 1 or m.geom_type[geoms[0]] != mujoco.mjtGeom.mjGEOM_BOX:
        raise ValueError(f'plane world object {self.object_names[i]!r} must be one box geom')
      boxes.append(np.concatenate([m.geom_pos[geoms[0], :2], m.geom_size[geoms[0], :2]]))
    # Per slot: the box's centre (x, y) and half extents in the body frame.
    self.footprint = np.asarray(boxes, np.float32)
    self.body_origin = m.body_pos[self.body_ids].astype(np.float32)       # [N, 3]
    self.slide_damping = m.dof_damping[self.dof_adr].astype(np.float32)   # [N]: x's.

  def _bind_joints(self, m) -> None:
    """Addresses of the objects' planar joints (x, y, yaw, consecutive); no finger."""
    for i in range(self.num_slots):
      ids = [m.joint(f'obj{i}/{a}').id for a in ('x', 'y', 'yaw')]
      types = [m.jnt_type[j] for j in ids]
      want = [mujoco.mjtJoint.mjJNT_SLIDE] * 2 + [mujoco.mjtJoint.mjJNT_HINGE]
      if types != want or list(np.diff(m.jnt_qposadr[ids])) != [1, 1]:
        raise ValueError(f'plane world object slot {i} needs consecutive joints x, y '
                         f'(slide) and yaw (hinge)')
    first = [m.joint(f'obj{i}/x').id for i in range(self.num_slots)]
    self.qpos_adr = m.jnt_qposadr[first]
    self.dof_adr = m.jnt_dofadr[first]
    self.finger_qpos = self.finger_dof = np.zeros(0, np.int64)
    self.finger_radius = 0.0   # A poke is a force at a point.

  # ---- state helpers -------------------------------------------------------------------

  def _planar(self, qpos):
    """Per slot: body origin xy [N, 2] and yaw [N] of one world's qpos."""
    idx = self.qpos_adr[:, None]
    xy = qpos[idx + np.arange(2)] + self.body_origin[:, :2]
    return xy, qpos[self.qpos_adr + 2]

  def pose_from_qpos(self, qpos: jax.Array) -> tuple[jax.Array, jax.Array]:
    xy, yaw = self._planar(qpos)
    origin = jnp.concatenate([xy, jnp.broadcast_to(self.body_origin[:, 2:], xy.shape[:-1] + (1,))],
                             -1)
    zero = jnp.zeros_like(yaw)
    quat = jnp.stack([jnp.cos(yaw / 2), zero, zero, jnp.sin(yaw / 2)], -1)
    return world_lib.centre_of_mass(origin, quat, self.com_offset, jnp), quat

  def jittered_layout(self, qpos: jax.Array, key: jax.Array, radius: float, turn: float):
    xy, yaw = self._planar(qpos)
    k_r, k_phi, k_turn = jax.random.split(key, 3)
    r = radius * jnp.sqrt(jax.random.uniform(k_r, (self.num_slots,)))
    phi = jax.random.uniform(k_phi, (self.num_slots,), maxval=2 * jnp.pi)
    shift = r[:, None] * jnp.stack([jnp.cos(phi), jnp.sin(phi)], -1)
    dyaw = jax.random.uniform(k_turn, (self.num_slots,), minval=-turn, maxval=turn)
    return xy + shift, yaw + dyaw, jnp.array(True)   # Nothing on a plane falls over.

  def initial_qpos(self, mask: jax.Array, xy: jax.Array, yaw: jax.Array) -> jax.Array:
    del mask   # Every slot stands.
    pose = jnp.concatenate([xy - self.body_origin[:, :2], yaw[:, None]], -1)
    return jnp.asarray(self.mj_model.qpos0).at[self.qpos_adr[:, None] + np.arange(3)].set(pose)

  def _pin(self, data: mjx.Data, mask: jax.Array, finger_xyz: jax.Array) -> mjx.Data:
    """No finger and nothing parked: the worlds with no applied force."""
    del mask, finger_xyz
    return data.replace(xfrc_applied=jnp.zeros_like(data.xfrc_applied))

  def _moving(self, qvel: jax.Array, mask: jax.Array) -> jax.Array:
    v = qvel[self.dof_adr[:, None] + np.arange(3)]
    moving = (jnp.linalg.norm(v[:, :2], axis=-1) > self.config.rest_speed) | (
        jnp.abs(v[:, 2]) > self.config.rest_angular_speed)
    return jnp.any(moving & mask)

  # ---- pokes -----------------------------------------------------------------------------

  def wrench(self, qpos: jax.Array, action: jax.Array) -> jax.Array:
    """One world's poke as applied forces: rows [N, 6] (force, torque about the centre of
    mass) of xfrc_applied for its objects, held for `sim.push_steps` steps. The force
    acts on the first object whose footprint lies within `sim.poke_reach` of p, at the
    footprint's point nearest p (p itself where it lies on it); the others get none."""
    xy, yaw = self._planar(qpos)
    pos, _ = self.pose_from_qpos(qpos)
    p, theta, length = action[:2], action[2], action[3]
    d = p - xy                                                            # [N, 2]
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    local = jnp.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], -1)
    centre, half = self.footprint[:, :2], self.footprint[:, 2:]
    nearest = centre + jnp.clip(local - centre, -half, half)             # On the box.
    reach = jnp.linalg.norm(local - nearest, axis=-1) <= self.config.poke_reach
    hit = reach & (jnp.cumsum(reach) == 1)                               # The first one.
    duration = self.config.push_steps * float(self.mj_model.opt.timestep)
    force = (length * self.slide_damping / duration)[:, None] * jnp.stack(
        [jnp.cos(theta), jnp.sin(theta)])                                 # [N, 2]
    at = xy + jnp.stack([c * nearest[:, 0] - s * nearest[:, 1],
                         s * nearest[:, 0] + c * nearest[:, 1]], -1)      # World frame.
    r = at - pos[:, :2]
    torque = r[:, 0] * force[:, 1] - r[:, 1] * force[:, 0]
    zeros = jnp.zeros_like(torque)
    rows = jnp.stack([force[:, 0], force[:, 1], zeros, zeros, zeros, torque], -1)
    return jnp.where(hit[:, None], rows, 0.0)

  def _poke_program(self, state: world_lib.State, action: jax.Array,
                    poking: jax.Array | None = None):
    """A batch's poke as `_simulate` runs it: the force of each world's poke for
    `sim.push_steps` steps, then steps until its objects rest; worlds not `poking` [B]
    get no force."""
    mask = state.object_mask
    n = self.config.push_steps
    rows = jax.vmap(self.wrench)(state.data.qpos, action)                  # [B, N, 6]
    data = self._pin(state.data, mask, None)
    dtype = data.xfrc_applied.dtype

    def busy(d, i):
      return (i < n) | self._settling(d, mask, i - n)

    def drive(d, i):
      on = i < n if poking is None else (i < n) & poking
      return d.replace(xfrc_applied=d.xfrc_applied.at[:, self.body_ids].set(
          jnp.where(on[:, None, None], rows, 0.0).astype(dtype)))

    return data, busy, drive
