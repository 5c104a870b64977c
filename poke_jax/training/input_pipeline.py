"""Batches of poke pairs from the TFDS dataset, as a pure function of the training step.

Batch indices come from (seed, epoch) permutations, so step s always sees the same pairs:
a resumed run reads exactly what an uninterrupted one would. Two modes
(`train.data_on_device`):
  on device: the whole split is loaded once into device memory (sharded over the batch
    axis of the mesh is not needed: each step gathers its batch), and batches are
    gathered inside the jitted step; best when the split fits, since nothing crosses the
    host boundary per step (the 64 x 64 default: 100K pairs are 2.5 GB).
  host: the TFDS data source is read with random access by a background thread that
    prefetches batches and puts them on the devices (for datasets that do not fit).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from google.protobuf import message
from tensorflow_datasets.core import decode
from tensorflow_datasets.proto import tf_example_pb2

from poke_jax import prefetch as prefetch_lib

TRAIN_FEATURES = ('image_before', 'image_after', 'location_bin', 'angle_bin', 'length_bin',
                  'poke', 'executed')


@functools.lru_cache(maxsize=2)
def _permutation(seed: int, epoch: int, size: int) -> np.ndarray:
  return np.random.default_rng([seed, epoch]).permutation(size)


def batch_indices(seed: int, step: int, batch_size: int, size: int) -> np.ndarray:
  """Indices of the pairs of training step `step`: consecutive slices of per-epoch
  permutations (a batch may straddle two epochs)."""
  start = step * batch_size
  out = []
  while len(out) < batch_size:
    epoch, offset = divmod(start + len(out), size)
    perm = _permutation(seed, epoch, size)
    out.extend(perm[offset:offset + batch_size - len(out)])
  return np.asarray(out, np.int64)


class Head:
  """The first `size` examples of a random-access source (`train.num_examples`), with the
  source's other attributes (its `dataset_info`) passed through."""

  def __init__(self, source, size: int):
    if not 0 < size <= len(source):
      raise ValueError(f'train.num_examples={size}: the train split has {len(source)} pairs')
    self.source, self.size = source, size

  def __len__(self) -> int:
    return self.size

  def _check(self, i: int) -> int:
    if not -self.size <= i < self.size:
      raise IndexError(f'index {i} outside the first {self.size} examples')
    return i % self.size

  def __getitem__(self, i):
    return self.source[self._check(int(i))]

  def __getitems__(self, indices):
    return self.source.__getitems__([self._check(int(i)) for i in indices])

  def __getattr__(self, name):
    return getattr(self.source, name)


_DECODE = decode.DeserializeMethod.DESERIALIZE_AND_DECODE

# What `Goals` reads of every pair.
GOAL_FEATURES = ('episode_id', 'step', 'length_bin')


def read(source, indices, features=TRAIN_FEATURES) -> dict[str, np.ndarray]:
  """`features` (the training features) of `indices` of a TFDS data source, stacked."""
  return _fill(source, list(map(int, indices)), features)


def read_all(source, chunk: int = 1024, features=TRAIN_FEATURES) -> dict[str, np.ndarray]:
  """`features` of every example of `source`, in order, as arrays [N, ...].

  Each feature's array is allocated once and filled in place, chunk by chunk: a 100K-pair
  split at 227 x 227 holds 31 GB of images, and stacking chunks and then concatenating
  them copied each byte twice into fresh memory. The records are parsed here
  (`_parse_into`), not decoded by TFDS example by example: TFDS's decoding holds the GIL
  for most of a read (on one H100's host 16 threads read 18,000 pairs at 227 x 227 in 16.8
  to 18.1 s, one thread in 12.8 to 14.7 s; experiments/results/benchmarks.md), and the
  parsing leaves it mostly to array_record's reading threads
  (experiments/results/read_all/fast_parse_cpu.txt)."""
  n = len(source)
  if not n:
    raise ValueError('no examples to read: the source is empty')
  out = None
  for start in range(0, n, chunk):
    out = _fill(source, list(range(start, min(start + chunk, n))), features, out, start, n)
  return out


def _serialized(source, indices: list[int]):
  """(the serialized records of `indices`, the features that decode them) of a TFDS data
  source or a `Head` of one that decodes its records in full (no `decoders`); None for
  other sources."""
  if isinstance(source, Head):
    indices = [source._check(i) for i in indices]   # pylint: disable=protected-access
    source = source.source
  raw, info = getattr(source, 'data_source', None), getattr(source, 'dataset_info', None)
  if (raw is None or getattr(info, 'features', None) is None
      or getattr(source, 'decoders', None) is not None
      or getattr(source, 'deserialize_method', _DECODE) != _DECODE):
    return None    # Its examples are not TFDS's full decoding of the records.
  return raw.__getitems__(indices), info.features


def _parse_into(out: dict[str, np.ndarray], records, start: int) -> None:
  """Rows start, start + 1, ... of `out`'s arrays from the serialized tf.train.Examples
  `records`: a feature stored as bytes is the array's raw bytes, the others its values."""
  for i, record in enumerate(records, start):
    stored = tf_example_pb2.Example.FromString(record).features.feature
    for k, array in out.items():
      f = stored[k]
      kind = f.WhichOneof('kind')
      if kind == 'bytes_list':
        array[i] = np.frombuffer(f.bytes_list.value[0], array.dtype).reshape(array.shape[1:])
      else:
        array[i] = np.asarray(getattr(f, kind).value).reshape(array.shape[1:])


def _fill(source, indices: list[int], features, out=None, start: int = 0,
          size: int | None = None) -> dict[str, np.ndarray]:
  """`features` of examples `indices` of `source` in rows start, start + 1, ... of `out`
  (allocated for `size` rows, default len(indices), where None). Each call checks its first
  record's parse against TFDS's decoding, and decodes with TFDS where they differ (a
  feature stored otherwise) or the source gives no serialized records."""
  if not indices:
    raise ValueError('no examples to read: the index list is empty')
  got = _serialized(source, indices)
  if got is not None:
    records, decoder = got
    reference = decoder.deserialize_example_np(records[0])
  else:
    records, reference = None, source[indices[0]]
  if out is None:
    out = {k: np.empty((size or len(indices),) + np.shape(reference[k]),
                       np.asarray(reference[k]).dtype) for k in features}
  if records is not None:
    try:
      _parse_into(out, records, start)
      if all(np.array_equal(out[k][start], reference[k],
                            equal_nan=np.issubdtype(out[k].dtype, np.inexact)) for k in out):
        return out
    except (KeyError, IndexError, ValueError, TypeError, message.DecodeError):
      pass
  examples = source.__getitems__(indices)
  for k, array in out.items():
    for i, example in enumerate(examples, start):
      array[i] = example[k]
  return out


def successors(episode: np.ndarray, step: np.ndarray, horizon: int) -> np.ndarray:
  """[N, horizon] int64 of pairs' `episode` and `step` [N]: column c of row i is the index
  of the pair c pokes after pair i in the same episode (whose after-image shows the scene
  c + 1 pokes after pair i's before-image), -1 where there is none; column 0 is i."""
  where = {(e, s): i for i, (e, s) in enumerate(zip(episode.tolist(), step.tolist()))}
  return np.asarray([[where.get((e, s + c), -1) for c in range(horizon)]
                     for e, s in zip(episode.tolist(), step.tolist())],
                    np.int64).reshape(len(episode), horizon)


class Goals:
  """Far goals for training (`train.goal_pokes` K > 1): a share `fraction` of a batch's
  pairs whose poke moved something and whose episode goes on after them (an episode's
  last pair has no later one) keep their before-image and labels, but their after-image
  is that of the pair c pokes later in the same episode (c uniform over the 1 .. K - 1
  the episode has): the scene 2 to K pokes after the before-image, a goal labelled with
  the first poke towards it. One-poke pairs never show a goal farther than one poke
  moves an object, which is what planning towards far goals asks the inverse model to
  read."""

  def __init__(self, source, horizon: int, fraction: float, no_poke_bin: int, seed: int,
               fields: dict[str, np.ndarray] | None = None):
    """`fields`: the source's GOAL_FEATURES where already read (`read_all`), else read."""
    fields = read_all(source, features=GOAL_FEATURES) if fields is None else fields
    self.table = successors(fields['episode_id'], fields['step'], horizon)
    self.table[fields['length_bin'] == no_poke_bin, 1:] = -1   # No later poke follows from it.
    self.fraction, self.seed = float(fraction), int(seed)

  def after(self, step: int, indices: np.ndarray) -> np.ndarray:
    """The after-image's pair index for each of step `step`'s pairs `indices` (a pure
    function of the seed and step, as the batch indices are)."""
    rng = np.random.default_rng([self.seed, step, 7])
    rows = self.table[indices]
    later = rows[:, 1:] >= 0
    count = later.sum(1)
    far = (rng.random(len(indices)) < self.fraction) & (count > 0)
    pick = np.floor(rng.random(len(indices)) * np.maximum(count, 1)).astype(np.int64)
    column = 1 + np.argmax(np.cumsum(later, 1) > pick[:, None], 1)   # The pick-th later pair.
    return np.where(far, rows[np.arange(len(indices)), np.where(far, column, 0)], indices)


def nbytes(source) -> int:
  """Bytes of the training features of the whole source (from one example)."""
  ex = source[0]
  return len(source) * sum(np.asarray(ex[k]).nbytes for k in TRAIN_FEATURES)


class HostBatches:
  """Prefetching iterator of device batches for steps start, start + 1, ..."""

  def __init__(self, source, seed, batch_size, start_step, put, prefetch: int = 2,
               goals: Goals | None = None):
    """`put` makes device arrays of a host batch (e.g. `trainer.global_array`); `goals`
    (None: every pair as stored) gives far goals' after-images."""
    def batches():
      step = start_step
      while True:
        indices = batch_indices(seed, step, batch_size, len(source))
        batch = read(source, indices)
        if goals is not None:
          after = goals.after(step, indices)
          batch['image_after'] = read(source, after, ('image_after',))['image_after']
          batch['one_poke'] = after == indices
        yield put(batch)
        step += 1

    self._batches = prefetch_lib.Background(batches(), prefetch)

  def __next__(self):
    return next(self._batches)

  def close(self):
    self._batches.close()


def gather(data: dict[str, jax.Array], indices: jax.Array,
           after: jax.Array | None = None) -> dict[str, jax.Array]:
  """On-device batch: data[indices] for every feature (inside jit); with `after` (far
  goals, `Goals.after`), the after-images of pairs `after` and `one_poke` marking the
  pairs whose after-image is their own."""
  batch = {k: jnp.take(v, indices, axis=0) for k, v in data.items()}
  if after is not None:
    batch['image_after'] = jnp.take(data['image_after'], after, axis=0)
    batch['one_poke'] = after == indices
  return batch
