"""The same poking world on MuJoCo's C engine, multithreaded, for data generation on CPUs.

`CpuPhysics` runs `place`, `reset` and `poke` exactly as `PokeWorld` does (a copy of its
compiled MjModel, same scene layouts from `PokeWorld.sample_scene`, same finger schedule, same
pinning of the finger and parked objects, same rest test and step caps), but steps with
`mujoco.rollout` over a pool of MjData, one per thread. On a 2-core CPU this is far faster
than MJX, which pays for its batching with dense, broad-phase-free collision work. States
are numpy arrays on the host; `geom_poses` gives what the JAX renderer needs. It steps a
copy of the model with MuJoCo's automatic reset of a diverged world turned off: a world
whose physics diverges keeps its non-finite or runaway state, for `world.sound` to find
(as on MJX), instead of jumping to the model's initial positions unnoticed.
"""

from __future__ import annotations

import copy
import dataclasses
import os

import jax
import mujoco
import numpy as np
from mujoco import rollout

from poke_jax.sim import world as world_lib

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED


@dataclasses.dataclass
class CpuState:
  """A batch of world states on the host (numpy), the C engine's counterpart of `State`."""
  qpos: np.ndarray         # [B, nq] float64
  qvel: np.ndarray         # [B, nv]
  object_mask: np.ndarray  # [B, N] bool
  num_steps: np.ndarray    # [B] int32 physics steps of the last reset or poke


class CpuPhysics:
  """Batched `place`, `reset` and `poke` of a `PokeWorld` on MuJoCo C."""

  def __init__(self, world: world_lib.PokeWorld, num_threads: int | None = None):
    if world.POKE != 'finger':
      raise ValueError(f'the C engine runs the arena and its finger; {type(world).__name__} '
                       f'runs on MJX (data.backend=mjx)')
    self.world = world
    self.config = world.config
    m = self.model = copy.deepcopy(world.mj_model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    self.num_threads = num_threads or os.cpu_count() or 1
    self._datas = [mujoco.MjData(m) for _ in range(self.num_threads)]
    # A thread pool of this instance's own, so that rollouts of two instances (object pools
    # simulated side by side) may run at once: on MuJoCo's one persistent pool they crash.
    self._rollout = rollout.Rollout(nthread=self.num_threads if self.num_threads > 1 else 0)
    self._scratch = mujoco.MjData(m)
    self._nstate = mujoco.mj_stateSize(m, STATE_SPEC)
    self._ncontrol = mujoco.mj_stateSize(m, CONTROL_SPEC)
    assert self._ncontrol == m.nu + 6 * m.nbody
    self._sample_scene = jax.jit(jax.vmap(world.sample_scene))
    self._initial_qpos = jax.jit(jax.vmap(world.initial_qpos))
    self._targets = jax.jit(jax.vmap(lambda a: world_lib.finger_targets(
        self.config, *world_lib.poke_endpoints(a))))
    self._obj_qpos = world.qpos_adr[:, None] + np.arange(7)
    self._obj_dof = world.dof_adr[:, None] + np.arange(6)
    self._park = np.concatenate([world.park_qpos, np.tile([1.0, 0, 0, 0], (world.num_slots, 1))], -1)

  def close(self) -> None:
    """Stops this instance's rollout threads (the instance itself, which its jitted
    functions refer to, waits for the cyclic garbage collector)."""
    if self._rollout is not None:
      self._rollout.close()
      self._rollout = None

  def __enter__(self) -> 'CpuPhysics':
    return self

  def __exit__(self, *exc) -> None:
    self.close()

  # ---- state plumbing -------------------------------------------------------------------

  def _pin(self, qpos, qvel, mask, finger_xyz):
    """Finger at `finger_xyz` at rest, parked objects at their spots; returns xfrc too."""
    qpos, qvel = qpos.copy(), qvel.copy()
    qpos[:, self._obj_qpos] = np.where(mask[..., None], qpos[:, self._obj_qpos], self._park)
    qpos[:, self.world.finger_qpos] = finger_xyz
    qvel[:, self._obj_dof] = np.where(mask[..., None], qvel[:, self._obj_dof], 0.0)
    qvel[:, self.world.finger_dof] = 0.0
    xfrc = np.zeros((len(qpos), self.model.nbody, 6))
    xfrc[:, self.world.body_ids, 2] = np.where(mask, 0.0, self.world.object_mass * world_lib.GRAVITY)
    return qpos, qvel, xfrc

  def _full_state(self, qpos, qvel):
    out = np.empty((len(qpos), self._nstate))
    d = self._scratch
    for b in range(len(qpos)):
      d.time = 0.0
      d.qpos[:], d.qvel[:] = qpos[b], qvel[b]
      mujoco.mj_getState(self.model, d, out[b], STATE_SPEC)
    return out

  def _split_state(self, states):
    nq, nv = self.model.nq, self.model.nv
    return states[..., 1:1 + nq], states[..., 1 + nq:1 + nq + nv]

  def _run(self, qpos, qvel, ctrl, xfrc):
    """Rolls out ctrl [B, T, nu] with constant xfrc [B, nbody, 6]; all T states."""
    steps = ctrl.shape[1]
    control = np.concatenate([ctrl, np.broadcast_to(xfrc.reshape(len(ctrl), 1, -1),
                                                    (len(ctrl), steps, xfrc[0].size))], -1)
    datas = self._datas if self.num_threads > 1 else self._datas[0]
    states, _ = self._rollout.rollout(self.model, datas, self._full_state(qpos, qvel),
                                      np.ascontiguousarray(control), control_spec=CONTROL_SPEC)
    return self._split_state(states)

  def _settle(self, qpos, qvel, mask):
    """Retracts the finger and steps until present objects rest (as PokeWorld._settle)."""
    cfg = self.config
    retract = np.asarray(cfg.retract, np.float64)
    qpos, qvel, xfrc = self._pin(qpos, qvel, mask, retract)
    cap = cfg.settle_steps
    ctrl = np.broadcast_to(retract, (len(qpos), cap, 3))
    traj_q, traj_v = self._run(qpos, qvel, ctrl, xfrc)
    v = traj_v[:, :, self._obj_dof]                                   # [B, T, N, 6]
    moving = (np.linalg.norm(v[..., :3], axis=-1) > cfg.rest_speed) | (
        np.linalg.norm(v[..., 3:], axis=-1) > cfg.rest_angular_speed)
    rest = ~np.any(moving & mask[:, None], axis=-1)                   # [B, T] after t+1 steps
    steps_taken = np.arange(1, cap + 1)
    done = rest & (steps_taken >= cfg.min_settle_steps)
    done[:, -1] = True
    steps = steps_taken[np.argmax(done, axis=1)]
    if cfg.min_settle_steps > cap:
      steps[:] = cap
    idx = np.arange(len(qpos))
    return traj_q[idx, steps - 1], traj_v[idx, steps - 1], steps.astype(np.int32)

  # ---- the pure-function counterparts ---------------------------------------------------

  def place(self, mask, xy, yaw) -> CpuState:
    """Batched `PokeWorld.place`: mask [B, N], xy [B, N, 2], yaw [B, N]."""
    mask = np.asarray(mask, bool)
    qpos = np.asarray(self._initial_qpos(mask, xy, yaw), np.float64)
    qvel = np.zeros((len(qpos), self.model.nv))
    qpos, qvel, steps = self._settle(qpos, qvel, mask)
    return CpuState(qpos, qvel, mask, steps)

  def reset(self, keys: jax.Array) -> CpuState:
    """Batched `PokeWorld.reset` for keys [B]: the same layouts as MJX for the same keys."""
    mask, xy, yaw = self._sample_scene(keys)
    return self.place(np.asarray(mask), xy, yaw)

  def poke(self, state: CpuState, actions) -> CpuState:
    """Batched `PokeWorld.poke` with actions [B, 4]."""
    actions = np.asarray(actions, np.float32)
    cfg = self.config
    targets = np.asarray(self._targets(actions), np.float64)           # [B, T, 3]
    start = targets[:, 0].copy()
    start[:, 2] = cfg.hover_height
    qpos, qvel, xfrc = self._pin(state.qpos, state.qvel, state.object_mask, start)
    traj_q, traj_v = self._run(qpos, qvel, targets, xfrc)
    qpos, qvel, steps = self._settle(traj_q[:, -1], traj_v[:, -1], state.object_mask)
    return CpuState(qpos, qvel, state.object_mask, steps + targets.shape[1])

  def object_pose(self, state: CpuState) -> tuple[np.ndarray, np.ndarray]:
    """Centres of mass [B, N, 3] and wxyz quaternions [B, N, 4] of all slots."""
    quat = state.qpos[:, self._obj_qpos[:, 3:]]
    return world_lib.centre_of_mass(state.qpos[:, self._obj_qpos[:, :3]], quat,
                                    self.world.com_offset), quat

  def geom_poses(self, state: CpuState) -> tuple[np.ndarray, np.ndarray]:
    """geom_xpos [B, ngeom, 3] and geom_xmat [B, ngeom, 3, 3], for the JAX renderer."""
    d = self._scratch
    xpos = np.empty((len(state.qpos), self.model.ngeom, 3), np.float32)
    xmat = np.empty((len(state.qpos), self.model.ngeom, 3, 3), np.float32)
    for b in range(len(state.qpos)):
      d.qpos[:] = state.qpos[b]
      mujoco.mj_kinematics(self.model, d)
      xpos[b], xmat[b] = d.geom_xpos, d.geom_xmat.reshape(-1, 3, 3)
    return xpos, xmat
