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
            whose: str, hint: str = '', expected_digest: str | None = None, part: str = ''):
  """`target`'s pytree (a TrainState or its parameters) restored from checkpoint `step`.

  With `part` (e.g. 'params'), `target` is that entry of the checkpoint alone: the rest is
  restored in the layout stored with it (read from its metadata), so that a caller needs
  no knowledge of what else was saved (the optimizer's state, say), and `part` is
  returned. A checkpoint whose stored shapes or structure do not fit `target` is a
  ValueError naming the step and the workdir; one that cannot be read, or whose contents
  differ from `expected_digest` (`digest` at save time; None: not checked), is a
  CorruptCheckpoint.
  """
  abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, target)
  stored = _stored(manager, step)
  misfit = _misfit(stored, abstract, part)
  if misfit:
    raise ValueError(f'checkpoint at step {step} in {workdir} does not fit the model of '
                     f'{whose}: {misfit}' + (f'; {hint}' if hint else ''))
  if part:
    if stored is None:
      raise CorruptCheckpoint(f'checkpoint at step {step} in {workdir} cannot be read: it '
                              f'has no metadata')
    abstract = {**jax.tree_util.tree_map(lambda m: jax.ShapeDtypeStruct(m.shape, m.dtype),
                                         dict(stored)), part: abstract}
  try:
    restored = manager.restore(step, args=ocp.args.StandardRestore(abstract))
  except Exception as e:  # pylint: disable=broad-except  (orbax raises bare Exceptions)
    # The stored shapes fit (`_misfit`): what fails now is reading the data.
    raise CorruptCheckpoint(f'checkpoint at step {step} in {workdir} cannot be read: '
                            f'{_first_line(e)}') from e
  # An order digest follows the saved pytree's own leaf order, which a restore in the
  # stored layout (`part`) does not reproduce: only path digests are checked there.
  checkable = not part or (expected_digest or '').startswith(PATH_DIGEST)
  if checkable and not matches(restored, expected_digest):
    raise CorruptCheckpoint(f'checkpoint at step {step} in {workdir} is corrupt: its '
                            f'contents differ from the digest written with it')
  return restored[part] if part else restored


def _path(keys) -> str:
  """A leaf's key path as `[a][0][b]`, alike for attribute, dict and sequence keys."""
  return re.sub(r'\.(\w+)', r'[\1]', jax.tree_util.keystr(keys)).replace("'", '')


def _stored(manager: ocp.CheckpointManager, step: int):
  """Checkpoint `step`'s stored tree of array metadata (read before any array), or None."""
  # The item's handler reads the tree's metadata alone; a checkpointer would also look for
  # the step's metadata file in the item's directory, where a manager never writes it, and
  # warn on every restore that it is missing.
  handler = ocp.StandardCheckpointHandler()
  try:
    stored = handler.metadata(manager.directory / str(step) / 'default')
  except Exception:  # pylint: disable=broad-except  (no metadata: restore decides)
    return None
  finally:
    handler.close()
  return getattr(stored, 'item_metadata', stored)


def _misfit(stored, abstract, part: str = '') -> str:
  """Where the `stored` shapes (`_stored`; of its entry `part` alone if given) differ from
  `abstract`'s, '' if they agree or there is no metadata. Checking first keeps a restore
  that cannot fit from starting reads it would leave in flight."""
  try:
    shapes = {_path(k): tuple(v.shape)
              for k, v in jax.tree_util.tree_flatten_with_path(stored)[0]
              if getattr(v, 'shape', None) is not None}
  except Exception:  # pylint: disable=broad-except  (unreadable metadata: restore decides)
    return ''
  if not shapes:
    return ''
  prefix = f'[{part}]' if part else ''
  if part:
    shapes = {k: v for k, v in shapes.items() if k.startswith(prefix)}
  wanted = {prefix + _path(k): tuple(np.shape(v))
            for k, v in jax.tree_util.tree_flatten_with_path(abstract)[0]}
  for name, shape in wanted.items():
    if name not in shapes:
      return f'it has no {name}'
    if shapes[name] != shape:
      return f'{name} has shape {shapes[name]} there, {shape} in the model'
  extra = sorted(set(shapes) - set(wanted))
  return f'it has {extra[0]}, which the model lacks' if extra else ''


# Digests keyed by leaf paths carry this prefix; plain hex digests are order digests.
PATH_DIGEST = 'path-sha256:'


def _leaf_bytes(a) -> tuple[bytes, bytes]:
  """(dtype and shape, data) of a leaf; integers as int64, so that a step counter restored
  as another integer type (or from a Python int) hashes alike."""
  a = np.asarray(a)
  a = np.ascontiguousarray(a.astype(np.int64) if a.dtype.kind in 'iub' else a)
  return f'{a.dtype}{a.shape}'.encode(), a.tobytes()


def _sha256(items) -> str:
  """Hex sha256 over (key, leaf) pairs: each key's bytes, then its leaf's (`_leaf_bytes`)."""
  h = hashlib.sha256()
  for key, leaf in items:
    head, data = _leaf_bytes(leaf)
    h.update(key + head)
    h.update(data)
  return h.hexdigest()


def digest(tree) -> str:
  """sha256 of a pytree's arrays keyed by their paths (path, dtype, shape and bytes of each
  leaf, in path order): a dataclass and the nested dict it is stored as have the same
  digest, so a checkpoint can be checked without the program that saved it."""
  leaves = jax.tree_util.tree_flatten_with_path(to_host(tree))[0]
  named = sorted(((_path(k), v) for k, v in leaves), key=lambda kv: kv[0])
  return PATH_DIGEST + _sha256((name.encode(), leaf) for name, leaf in named)


def order_digest(tree) -> str:
  """sha256 of a pytree's arrays in tree order (dtype, shape and bytes of each leaf), as
  checkpoint digests without the `PATH_DIGEST` prefix are."""
  return _sha256((b'', leaf) for leaf in jax.tree_util.tree_leaves(to_host(tree)))


def matches(tree, expected: str | None) -> bool:
  """Whether `tree` has the digest `expected` (a path or an order digest; None: True)."""
  if expected is None:
    return True
  return (digest(tree) if expected.startswith(PATH_DIGEST) else order_digest(tree)) == expected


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
