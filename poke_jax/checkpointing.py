"""Checkpoints that say when they cannot be trusted: restores checked against the model's
shapes before any array is read, digests of what was saved, and finiteness.

Used by training (which writes checkpoints and their digests) and by loading a trained
model's parameters (`evaluation.checkpoints`), which does not depend on training.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import re

import jax
import numpy as np
import orbax.checkpoint as ocp


class CorruptCheckpoint(ValueError):
  """A checkpoint that cannot be read or whose contents differ from their digest."""


def to_host(tree):
  """Replicated jax.Arrays (metrics, the step) -> numpy, from this process's first shard
  (`jax.device_get` cannot fetch arrays that span other processes' devices)."""
  return jax.tree_util.tree_map(
      lambda x: np.asarray(x.addressable_data(0)) if isinstance(x, jax.Array) else x, tree)


def _first_line(e: BaseException) -> str:
  text = str(e).strip()
  return (text.splitlines()[0] if text else type(e).__name__)[:200]


def restore(manager: ocp.CheckpointManager, step: int, target, workdir: pathlib.Path,
            whose: str, hint: str = '', expected_digest: str | None = None):
  """`target`'s pytree (a TrainState or its parameters) restored from checkpoint `step`.

  A checkpoint whose stored shapes or structure do not fit `target` is a ValueError
  naming the step and the workdir; one that cannot be read, or whose contents differ from
  `expected_digest` (`digest` at save time; None: not checked), is a CorruptCheckpoint.
  """
  abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, target)
  misfit = _misfit(manager, step, abstract)
  if misfit:
    raise ValueError(f'checkpoint at step {step} in {workdir} does not fit the model of '
                     f'{whose}: {misfit}' + (f'; {hint}' if hint else ''))
  try:
    restored = manager.restore(step, args=ocp.args.StandardRestore(abstract))
  except Exception as e:  # pylint: disable=broad-except  (orbax raises bare Exceptions)
    # The stored shapes fit (`_misfit`): what fails now is reading the data.
    raise CorruptCheckpoint(f'checkpoint at step {step} in {workdir} cannot be read: '
                            f'{_first_line(e)}') from e
  if expected_digest is not None and digest(restored) != expected_digest:
    raise CorruptCheckpoint(f'checkpoint at step {step} in {workdir} is corrupt: its '
                            f'contents differ from the digest written with it')
  return restored


def _path(keys) -> str:
  """A leaf's key path as `[a][0][b]`, alike for attribute, dict and sequence keys."""
  return re.sub(r'\.(\w+)', r'[\1]', jax.tree_util.keystr(keys)).replace("'", '')


def _misfit(manager: ocp.CheckpointManager, step: int, abstract) -> str:
  """Where checkpoint `step`'s stored shapes (its metadata, read before any array) differ
  from `abstract`'s, '' if they agree or the metadata cannot be read. Checking first
  keeps a restore that cannot fit from starting reads it would leave in flight."""
  try:
    stored = ocp.StandardCheckpointer().metadata(manager.directory / str(step) / 'default')
    stored = getattr(stored, 'item_metadata', stored)
    shapes = {_path(k): tuple(v.shape)
              for k, v in jax.tree_util.tree_flatten_with_path(stored)[0]
              if getattr(v, 'shape', None) is not None}
  except Exception:  # pylint: disable=broad-except  (no metadata: restore decides)
    return ''
  if not shapes:
    return ''
  wanted = {_path(k): tuple(np.shape(v))
            for k, v in jax.tree_util.tree_flatten_with_path(abstract)[0]}
  for name, shape in wanted.items():
    if name not in shapes:
      return f'it has no {name}'
    if shapes[name] != shape:
      return f'{name} has shape {shapes[name]} there, {shape} in the model'
  extra = sorted(set(shapes) - set(wanted))
  return f'it has {extra[0]}, which the model lacks' if extra else ''


def digest(tree) -> str:
  """sha256 of a pytree's arrays (dtype, shape and bytes of each leaf, in tree order).
  Integer leaves are hashed as int64, so that a step counter restored as another integer
  type (or from a Python int) has the same digest."""
  h = hashlib.sha256()
  for leaf in jax.tree_util.tree_leaves(to_host(tree)):
    a = np.asarray(leaf)
    a = np.ascontiguousarray(a.astype(np.int64) if a.dtype.kind in 'iub' else a)
    h.update(f'{a.dtype}{a.shape}'.encode())
    h.update(a.tobytes())
  return h.hexdigest()


def all_finite(tree) -> bool:
  return all(bool(np.all(np.isfinite(np.asarray(x)))) for x in jax.tree_util.tree_leaves(tree)
             if np.issubdtype(np.asarray(x).dtype, np.inexact))


DIGESTS_FILE = 'checkpoint_digests.json'


class Digests:
  """The digests of a run's checkpoints, WORKDIR/checkpoint_digests.json {step: sha256}
  (written by process 0; checkpoints of runs from before it have none and are not
  checked)."""

  def __init__(self, workdir: pathlib.Path, primary: bool = True):
    self.path, self.primary = workdir / DIGESTS_FILE, primary
    try:
      self.table = json.loads(self.path.read_text()) if self.path.is_file() else {}
    except ValueError:
      self.table = {}

  def get(self, step: int) -> str | None:
    return self.table.get(str(step))

  def record(self, step: int, value: str, keep) -> None:
    self.table = {k: v for k, v in self.table.items() if int(k) in set(keep)}
    self.table[str(step)] = value
    if self.primary:
      tmp = self.path.with_suffix('.tmp')
      tmp.write_text(json.dumps(self.table, sort_keys=True))
      tmp.replace(self.path)
