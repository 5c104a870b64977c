"""MJX's two implementations behind one interface: which one runs here, and what MuJoCo
Warp's kernels need that the JAX kernels do not.

MJX steps a world with JAX kernels (any device, vmappable per world) or with MuJoCo Warp's
(NVIDIA GPUs; one call steps a whole batch, whose worlds share contact and constraint
buffers). `PokeWorld` asks this module for everything that differs between them: the
device model (`put_model`), fresh data for a batch (`batch_data`) and which leaves of a
batch's data carry no world axis (`shared_leaves`). Two of these read MJX internals that
are not public API, named in `_warp_batch_axes` and `_quiet_solver_limits`, and
mujoco-mjx's range is pinned to the release they are written for; the backends'
agreement tests (tests/test_data.py) run the Warp kernels on the CPU, so a release that
moves them fails there first.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

IMPLS = ('jax', 'warp')


def warp_installed() -> bool:
  """Whether MuJoCo Warp's kernels are installed (warp-lang); they run on a CPU too, slowly."""
  # pylint: disable-next=g-import-not-at-top
  from mujoco.mjx import warp as mjx_warp
  return bool(mjx_warp.WARP_INSTALLED)


def warp_available() -> bool:
  """Whether MJX's Warp implementation can run here fast (warp-lang installed, a CUDA GPU)."""
  return warp_installed() and jax.default_backend() == 'gpu'


def resolve_impl(impl: str) -> str:
  """'auto' -> 'warp' where `warp_available()`, else 'jax'; other names unchanged."""
  if impl == 'auto':
    return 'warp' if warp_available() else 'jax'
  if impl not in IMPLS:
    raise ValueError(f"unknown MJX implementation {impl!r}: choose 'auto' or one of {IMPLS}")
  return impl


def put_model(m: mujoco.MjModel, impl: str) -> mjx.Model:
  """The device copy of `m` for implementation `impl` ('jax' or 'warp')."""
  if impl not in IMPLS:
    raise ValueError(f'unknown MJX implementation {impl!r}: choose one of {IMPLS}')
  if impl == 'jax':
    return mjx.put_model(m, impl='jax')
  import warp  # pylint: disable=g-import-not-at-top
  warp.config.quiet = True   # No banner on start.
  return _quiet_solver_limits(mjx.put_model(m, impl='warp'))


def _quiet_solver_limits(model: mjx.Model) -> mjx.Model:
  """Warp's kernels print a warning at every step that a solver iteration cap is reached;
  the C engine and MJX's JAX kernels stop there silently, as `option.iterations` asks.
  Overflow of the contact and constraint buffers still warns. (Reads MuJoCo Warp's
  private `OverflowType` and the model option's `_impl`.)"""
  # pylint: disable-next=g-import-not-at-top
  from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType
  quiet = OverflowType.ALL & ~(OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
  opt = model.opt.replace(_impl=model.opt._impl.replace(warn_overflow=int(quiet)))  # pylint: disable=protected-access
  return model.replace(opt=opt)


def _warp_batch_axes() -> dict:
  """MJX's table of which Warp `Data` fields carry a world axis (a private table) and its
  function naming a leaf's field."""
  # pylint: disable-next=g-import-not-at-top
  from mujoco.mjx._src.types import tree_path_to_attr_str
  from mujoco.mjx.warp import types as warp_types  # pylint: disable=g-import-not-at-top
  return warp_types._BATCH_DIM['Data'], tree_path_to_attr_str  # pylint: disable=protected-access


def shared_leaves(data: mjx.Data, impl: str):
  """Per leaf of a batch's data: True for buffers all worlds share (Warp's contacts), which
  carry no world axis; False for per-world leaves (every leaf of the JAX kernels')."""
  if impl == 'jax':
    return jax.tree_util.tree_map(lambda _: False, data)
  per_world, field = _warp_batch_axes()
  return jax.tree_util.tree_map_with_path(
      lambda path, _: not per_world.get(field(path), True), data)


def batch_data(m: mujoco.MjModel, model: mjx.Model, impl: str, qpos: jax.Array,
               contacts_per_world: int, constraints: int) -> mjx.Data:
  """Fresh data of a batch of worlds at positions qpos [B, nq]. Warp's buffers are sized
  for the batch: `contacts_per_world` contacts a world, `constraints` constraint rows."""
  batch = qpos.shape[0]
  if impl == 'jax':
    data = jax.vmap(lambda _: mjx.make_data(model))(qpos)
    return data.replace(qpos=qpos.astype(data.qpos.dtype))
  with jax.ensure_compile_time_eval():   # A host-side template, also when traced.
    template = mjx.make_data(m, impl='warp', naconmax=batch * contacts_per_world,
                             njmax=constraints)

  def widen(shared, leaf):
    leaf = np.asarray(leaf)
    if not shared:
      return jnp.broadcast_to(leaf, (batch,) + leaf.shape)
    if leaf.size and np.all(leaf == leaf.flat[0]):   # Not a large constant in the program.
      return jnp.full(leaf.shape, leaf.flat[0], leaf.dtype)
    return jnp.asarray(leaf)

  data = jax.tree_util.tree_map(widen, shared_leaves(template, impl), template)
  return data.replace(qpos=qpos.astype(data.qpos.dtype))
