"""The poke dataset as a TFDS builder (array_record, no TensorFlow needed).

  builder = dataset.builder(config, data_dir)       # DIR/data
  builder.download_and_prepare()                    # simulates; atomic on completion
  source = tfds.data_source('poke_dataset', data_dir=data_dir)   # random access

Splits are by episode, so validation and test hold scenes that train never saw; episode e
uses object pool e % num_pools. The config the dataset was built from is stored in its
metadata; `check_existing` refuses to mix datasets of different configs.
"""

from __future__ import annotations

import collections
import concurrent.futures
import errno
import itertools
import json
import math
import os
import pathlib
import shutil
import threading
import time

import ml_collections
import numpy as np
import tensorflow_datasets as tfds
import tqdm
from tensorflow_datasets.core import dataset_builder

from poke_jax import locks
from poke_jax import prefetch
from poke_jax import timing
from poke_jax.data import collect
from poke_jax.data import shards
from poke_jax.sim import mjx_impl
from poke_jax.sim import render as render_lib
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds

NAME = 'poke_dataset'
SPLITS = ('train', 'validation', 'test')


def episode_splits(config) -> dict[str, np.ndarray]:
  """Episode ids of each split: train first, then validation, then test."""
  d = config.data
  if d.num_pokes <= 0 or d.pokes_per_episode <= 0:
    raise ValueError(f'data.num_pokes={d.num_pokes} and data.pokes_per_episode='
                     f'{d.pokes_per_episode} must be positive')
  episodes = math.ceil(d.num_pokes / d.pokes_per_episode)
  n_val = max(1, round(d.validation_fraction * episodes)) if d.validation_fraction > 0 else 0
  n_test = max(1, round(d.test_fraction * episodes)) if d.test_fraction > 0 else 0
  n_train = episodes - n_val - n_test
  if n_train <= 0:
    raise ValueError(f'{episodes} episodes leave none for training after the held-out splits')
  ids = np.arange(episodes)
  return dict(train=ids[:n_train], validation=ids[n_train:n_train + n_val],
              test=ids[n_train + n_val:])


def features(config) -> tfds.features.FeaturesDict:
  h, w, k = config.render.height, config.render.width, config.sim.num_objects
  T, S = tfds.features.Tensor, tfds.features.Scalar
  # Images as raw bytes: TFDS's default stores a uint8 tensor as an int64 list, which it
  # fills one Python int at a time (most of the time of writing a pair).
  image = lambda: T(shape=(h, w, 3), dtype=np.uint8, encoding='bytes')
  return tfds.features.FeaturesDict({
      'image_before': image(),
      'image_after': image(),
      'location_bin': S(dtype=np.int32),
      'angle_bin': S(dtype=np.int32),
      'length_bin': S(dtype=np.int32),
      'no_poke': S(dtype=np.bool_),
      'executed': S(dtype=np.bool_),
      'poke': T(shape=(4,), dtype=np.float32),
      'poke_pixel': T(shape=(2,), dtype=np.float32),
      'object_pos_before': T(shape=(k, 3), dtype=np.float32),
      'object_pos_after': T(shape=(k, 3), dtype=np.float32),
      'object_quat_before': T(shape=(k, 4), dtype=np.float32),
      'object_quat_after': T(shape=(k, 4), dtype=np.float32),
      'object_id': T(shape=(k,), dtype=np.int32),
      'object_mask': T(shape=(k,), dtype=np.bool_),
      'episode_id': S(dtype=np.int64),
      'step': S(dtype=np.int32),
      'pool': S(dtype=np.int32),
  })


def config_fingerprint(config) -> str:
  """The parts of the config that determine the dataset, as canonical JSON."""
  data = {k: v for k, v in config.data.to_dict().items()
          if k not in ('batch_size', 'num_threads', 'compression', 'writers',
                        'concurrent_pools')}
  data['backend'] = resolve_backend(config)
  # MJX's kernels matter only to the mjx backend (and differ in float rounding alone).
  data['mjx_impl'] = mjx_impl.resolve_impl(config.data.mjx_impl) if data['backend'] == 'mjx' else None
  sim = config.sim.to_dict()
  if sim.get('world', 'arena') == 'arena':   # The arena's datasets keep the fingerprint they
    for field in PLANE_FIELDS:               # had before the plane world's fields.
      sim.pop(field, None)
  return json.dumps(dict(seed=config.seed, sim=sim,
                         render=config.render.to_dict(), data=data),
                    sort_keys=True, default=list)


PLANE_FIELDS = ('world', 'poke_reach')   # sim fields that only the plane world reads.


def resolve_backend(config) -> str:
  """`data.backend`, with 'auto' resolved (`collect.AUTO_BACKEND` where `sim.world` runs
  on it, else the world's one backend), checked against the backends that `sim.world`
  runs on."""
  backend = config.data.backend
  kind = scene.world_kind(config.sim)
  if backend == 'auto':
    choices = worlds.BACKENDS[kind]
    return collect.AUTO_BACKEND if collect.AUTO_BACKEND in choices else choices[0]
  if backend not in collect.BACKENDS:
    raise ValueError(f'unknown data.backend {backend!r}: choose auto, mjx or mujoco')
  if backend not in worlds.BACKENDS[kind]:
    raise ValueError(f'data.backend={backend!r} does not run sim.world={kind!r}: choose '
                     f'{" or ".join(worlds.BACKENDS[kind])}')
  return backend


class Stats:
  """Running outcome statistics of generated pokes."""

  def __init__(self, moved_threshold: float):
    self.threshold = moved_threshold
    self.pokes = self.moved = self.no_poke = 0
    self.diverged = 0   # Pokes undone because their physics diverged (`Collector.diverged`).
    self.translation = self.rotation = 0.0
    # Seconds during which batches were being simulated and rendered (compilation
    # included), and seconds the writing thread waited for them.
    self.simulate_s = self.wait_s = 0.0
    self.concurrent_pools = 1   # Object pools simulated side by side (`concurrent_pools`).
    # Writer processes (0: the writing thread serialized and wrote the shards itself),
    # the seconds they spent writing shards, summed, and the seconds from the
    # simulation's end to the last shard's.
    self.writers = 0
    self.write_s = self.drain_s = 0.0

  def add(self, columns: dict[str, np.ndarray]) -> None:
    """Counts a batch of examples (`Collector.steps_of`' columns)."""
    self.no_poke += int(np.sum(columns['no_poke']))
    poked = np.asarray(columns['executed'], bool)
    m = columns['object_mask'][poked]
    shift = np.linalg.norm(columns['object_pos_after'][poked]
                           - columns['object_pos_before'][poked], axis=-1)
    dot = np.abs(np.sum(columns['object_quat_after'][poked]
                        * columns['object_quat_before'][poked], -1))
    turn = 2 * np.arccos(np.clip(dot, 0, 1))
    self.pokes += int(poked.sum())
    self.moved += int(np.any((shift > self.threshold) & m, axis=1).sum())
    self.translation += float(np.where(m, shift, 0.0).max(axis=1, initial=0.0).sum())
    self.rotation += float(np.where(m, turn, 0.0).max(axis=1, initial=0.0).sum())

  def wall_split(self, seconds: float, total: int, compiled: timing.CompileTime) -> str:
    """Where the wall time went: the simulation (in its thread, with JAX's compilation
    of it) and the writing (TFDS's encoding, serialization and array_record's writes:
    in the writing thread, its wall time less its waits for the simulation; in writer
    processes, the seconds they spent, summed). The two overlap, so they may add up to
    more."""
    rate = lambda s: f'{total / max(s, 1e-9):.1f} pairs/s'
    side = (f', {self.concurrent_pools} pools side by side' if self.concurrent_pools > 1
            else '')
    head = (f'simulation {self.simulate_s:.1f} s ({rate(self.simulate_s)}{side}), of which '
            f'{compiled.describe()}; ')
    if not self.writers:
      writing = max(seconds - self.wait_s, 0.0)
      return head + (f'writing {writing:.1f} s ({rate(writing)}), waiting '
                     f'{self.wait_s:.1f} s for the simulation')
    plural = 'es' if self.writers > 1 else ''
    return head + (f'writing in {self.writers} process{plural} {self.write_s:.1f} s of theirs '
                   f'({rate(self.write_s)} in one), the last shard {self.drain_s:.1f} s '
                   f'after the simulation; the writing thread waited {self.wait_s:.1f} s '
                   f'for the simulation')

  def summary(self, seconds: float, total: int) -> str:
    n = max(self.pokes, 1)
    return (f'{total} pairs ({self.pokes} pokes, {total - self.pokes} without; '
            f'{self.no_poke} labelled no-poke) in {seconds:.1f} s, '
            f'{total / max(seconds, 1e-9):.1f} pairs/s; {100 * self.moved / n:.1f}% of pokes moved '
            f'an object > {100 * self.threshold:g} cm; per poke, most-moved object: mean '
            f'translation {100 * self.translation / n:.2f} cm, mean rotation '
            f'{np.degrees(self.rotation / n):.1f} deg'
            + (f'; {self.diverged} pokes whose physics diverged undone (pairs without a poke)'
               if self.diverged else ''))


# The shards' per-record compression (`data.compression`), as array_record names it:
# 'zstd:LEVEL', 'snappy' or 'uncompressed'; one record a chunk (random access). TFDS's
# own is zstd:3, which writes 150 MB/s on one H100's host at 227 x 227 (the 90K-pair
# train split of 100K pairs in 185 s, where TFDS wrote it after the simulation). On
# one core of a 2-core AMD EPYC zstd:3 writes 170 to 270 MB/s, zstd:1 1.4x to 1.5x as
# fast for 10% (64 x 64) to 30% (227 x 227) more disk; snappy's shards at 227 x 227 are
# 2.5x zstd:3's (experiments/results/shard_compression.md). Readers detect a chunk's
# compression. The options and the writer are `shards`'.
ZSTD_LEVELS = shards.ZSTD_LEVELS
TFDS_COMPRESSION = 'zstd:3'   # What a stored config without `data.compression` means.
shard_options = shards.shard_options
CompressedExampleWriter = shards.CompressedExampleWriter


# Pairs a shard holds at most: about SHARD_BYTES of images (`shard_sizes`).
SHARD_BYTES = 256 << 20


def shard_sizes(config, num_examples: int) -> list[int]:
  """The examples of each shard of a split of `num_examples`: as even as they come, each
  with about `SHARD_BYTES` of image bytes at most (two images a pair)."""
  pair_bytes = 2 * 3 * config.render.height * config.render.width
  per_shard = max(1, SHARD_BYTES // pair_bytes)
  count = max(1, math.ceil(num_examples / per_shard))
  return [len(part) for part in np.array_split(np.arange(num_examples), count)]


class _SplitStreams:
  """The examples of every split from one stream of (split, columns), split by split:
  `take(split, n)` gives the next n of `split` as columns, keeping the other splits'
  columns that come before them until their own `take`."""

  def __init__(self, stream):
    self._stream = stream
    self._waiting = collections.defaultdict(collections.deque)

  def take(self, split: str, n: int) -> dict[str, np.ndarray]:
    waiting, parts, have = self._waiting[split], [], 0
    while have < n:
      while not waiting:
        item = next(self._stream, None)
        if item is None:
          raise RuntimeError(f'the simulation ended {n - have} pairs short of a {split} shard')
        self._waiting[item[0]].append(item[1])
      columns = waiting.popleft()
      rows = shards.num_rows(columns)
      if have + rows > n:   # The rest waits for the next shard.
        cut = n - have
        waiting.appendleft({k: v[cut:] for k, v in columns.items()})
        columns, rows = {k: v[:cut] for k, v in columns.items()}, cut
      parts.append(columns)
      have += rows
    if len(parts) == 1:
      return parts[0]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

  def finish(self) -> None:
    """Ends the stream once every shard is written: runs the simulation to its end (its
    last statistics, its thread joined) and checks that no pair was left out."""
    left = sum(shards.num_rows(c) for w in self._waiting.values() for c in w)
    left += sum(shards.num_rows(c) for _, c in self._stream)
    if left:
      raise RuntimeError(f'{left} simulated pairs fell in no shard')


class PokeDataset(dataset_builder.FileReaderBuilder):
  """Random pokes: (image_before, image_after, poke) with labels and ground truth.

  Each split's shards are written as its pairs are made, in the order they are made
  (`_simulated_batches`), by `data.writers` processes side by side (`shards.Writer`):
  no example is written twice or read back before the last shard, so the writer keeps
  pace with the simulation instead of following it."""

  VERSION = tfds.core.Version('1.4.0')
  RELEASE_NOTES = {'1.0.0': 'First release.',
                   '1.1.0': 'Images stored as raw bytes (were int64 lists).',
                   '1.2.0': "'no_poke' labels pairs in which no object moved "
                            "data.no_poke_distance; 'executed' says whether a poke ran.",
                   '1.3.0': 'A poke whose physics diverged is undone (a step without a poke); '
                            "the C engine no longer resets a diverged world to the model's "
                            'initial positions.',
                   '1.4.0': 'Shards hold the pairs in the order they are made (object pools '
                            'in turn, batch by batch), not shuffled by key; the same pairs.'}

  def __init__(self, poke_config: ml_collections.ConfigDict | None = None, **kwargs):
    """`poke_config` None (as from `tfds.data_source`) reads it from the built dataset."""
    if poke_config is None:
      poke_config = stored_config(kwargs.get('data_dir') or tfds.core.constants.DATA_DIR)
    self._poke_config = poke_config
    self._backend = resolve_backend(poke_config)
    self.stats = Stats(poke_config.data.moved_threshold)
    self._collectors = {}
    super().__init__(file_format='array_record', **kwargs)

  def _info(self) -> tfds.core.DatasetInfo:
    info = self.dataset_info_from_configs(
        features=features(self._poke_config),
        metadata=tfds.core.MetadataDict(config=config_fingerprint(self._poke_config)),
        description=__doc__)
    # A builder of a dataset not yet built looks for TFDS's published metadata of its name
    # (`initialize_from_bucket`), which a poke dataset never has, and leaves an empty
    # temporary directory behind each time; there is nothing to look for.
    info.initialize_from_bucket = lambda: None
    return info

  def _example_writer(self) -> CompressedExampleWriter:
    return CompressedExampleWriter(self._compression())

  def _compression(self) -> str:
    return self._poke_config.data.get('compression', TFDS_COMPRESSION)

  def _download_and_prepare(self, dl_manager, download_config=None):
    """Each split's shards (`shard_sizes`), train first, all fed by one simulation of
    every split (`_simulate`): train's shards are written as the pairs come, the held-out
    splits' pairs, made beside them, held until their own shards. TFDS's
    `ShardBasedBuilder` would write the shards one after another in this thread; here
    `shards.Writer` writes them, the same records, in `data.writers` processes."""
    del dl_manager, download_config
    cfg = self._poke_config
    per_episode = cfg.data.pokes_per_episode
    splits = {name: ids for name, ids in episode_splits(cfg).items() if len(ids)}
    processes = shards.auto_processes(cfg.data.get('writers', -1))
    total = sum(len(ids) for ids in splits.values()) * per_episode
    bar = tqdm.tqdm(total=total, desc=f'writing ({processes or "this"} process'
                    f'{"es" if processes > 1 else ""})', unit='pair', position=1)
    writer = shards.Writer(self.info.features, self._compression(), processes, bar.update)
    self.stats.writers = processes
    streams = _SplitStreams(self._simulate(splits))
    templates, sizes = {}, {}
    try:
      for name, ids in splits.items():
        templates[name] = self._get_filename_template(split_name=name)
        sizes[name] = shard_sizes(cfg, len(ids) * per_episode)
        for index, n in enumerate(sizes[name]):
          path = templates[name].sharded_filepath(shard_index=index, num_shards=len(sizes[name]))
          writer.submit(path, streams.take(name, n))
      streams.finish()
      tic = time.perf_counter()
      lengths, num_bytes = writer.finish()
      self.stats.drain_s = time.perf_counter() - tic
    finally:
      writer.close()
      bar.close()
    self.stats.write_s = writer.busy_s
    infos, start = [], 0
    for name, n in sizes.items():
      assert lengths[start:start + len(n)] == n, (name, lengths[start:start + len(n)], n)
      infos.append(tfds.core.SplitInfo(name=name, shard_lengths=n,
                                       num_bytes=sum(num_bytes[start:start + len(n)]),
                                       filename_template=templates[name]))
      start += len(n)
    self.info.set_splits(tfds.core.SplitDict(infos))

  def _simulate(self, splits):
    """(split, columns) of every split's examples, in a fixed order: each simulated step's
    columns, cut by split. The batches are simulated and rendered in a background thread
    one batch ahead of the writing (`prefetch.Background`)."""
    split_of = {int(e): name for name, ids in splits.items() for e in ids}
    batches = prefetch.Background(self._simulated_batches(np.fromiter(split_of, np.int64)))
    try:
      while True:
        tic = time.perf_counter()
        batch = next(batches, None)
        self.stats.wait_s += time.perf_counter() - tic
        if batch is None:
          break
        for columns in batch:
          # Each run of rows of one split, in order, as views: a batch's episodes are
          # sorted and a split's are consecutive, so a batch holds a run or two.
          names = [split_of[e] for e in columns['episode_id'].tolist()]
          start = 0
          for name, run in itertools.groupby(names):
            end = start + len(list(run))
            yield name, (columns if end - start == len(names) else
                         {k: v[start:end] for k, v in columns.items()})
            start = end
    finally:
      batches.close()

  def _simulated_batches(self, episode_ids: np.ndarray):
    """The examples of `episode_ids`, a list of each step's columns per batch, each batch
    of one object pool and of one size per pool (so each jitted function compiles once
    per pool), the pools in turn: every stretch of a split holds all pools alike.

    With `data.concurrent_pools` k > 1, k pools simulate side by side: the batches are
    handed in their order to k threads, at most k in the making or waiting for the
    writing, and never two of one pool at once (a pool's collector runs one batch at a
    time); they come in the same order and hold the same pairs as one pool at a time."""
    cfg = self._poke_config
    pools = world_lib.num_pools(cfg.sim)
    episode_ids = np.sort(episode_ids)
    bar = tqdm.tqdm(total=len(episode_ids) * cfg.data.pokes_per_episode,
                    desc=f'simulating ({self._backend})', unit='pair')
    work = []   # (turn, pool, the batch's episode ids, the pool's batch size)
    for pool in range(pools):
      ids = episode_ids[episode_ids % pools == pool]
      if len(ids):
        size = math.ceil(len(ids) / math.ceil(len(ids) / cfg.data.batch_size))
        work += [(turn, pool, ids[start:start + size], size)
                 for turn, start in enumerate(range(0, len(ids), size))]
    work.sort(key=lambda w: w[:2])
    busy = {pool: threading.Lock() for _, pool, _, _ in work}   # The pools with work.
    together = min(concurrent_pools(cfg), len(busy) or 1)
    self.stats.concurrent_pools = together
    spans = []

    def simulate(pool, ids, size):
      with busy[pool]:
        tic = time.perf_counter()
        if pool not in self._collectors:
          self._collectors[pool] = collect.Collector(cfg, pool, self._backend)
        batch = list(self._collectors[pool].steps_of(ids, pad_to=size))
        spans.append((tic, time.perf_counter()))
      return batch

    threads = (concurrent.futures.ThreadPoolExecutor(together, 'pool')
               if together > 1 else None)
    pending = collections.deque()
    try:
      for i, (_, pool, ids, size) in enumerate(work):
        if threads is None:
          batch = simulate(pool, ids, size)
        else:
          while len(pending) < together and i + len(pending) < len(work):
            pending.append(threads.submit(simulate, *work[i + len(pending)][1:]))
          batch = pending.popleft().result()
        for columns in batch:
          self.stats.add(columns)
        bar.update(sum(shards.num_rows(c) for c in batch))
        yield batch
    finally:
      if threads is not None:      # Drops the batches not begun; waits for those begun.
        threads.shutdown(wait=True, cancel_futures=True)
      # Seconds during which some pool was simulating (its batches' spans, overlaps once).
      self.stats.simulate_s = timing.union_seconds(spans)
    self.stats.diverged = sum(c.diverged for c in self._collectors.values())
    bar.close()


def concurrent_pools(config) -> int:
  """Object pools simulated side by side (`data.concurrent_pools`, at least 1). Several at
  once overlap one pool's physics on the host's cores with another's rendering on the
  device (the C engine); MuJoCo Warp's kernels capture CUDA graphs on the device's one
  stream, which two programs at once break, so MJX with them runs one pool at a time."""
  k = config.data.get('concurrent_pools', 1)
  if k < 1:
    raise ValueError(f'data.concurrent_pools={k} must be at least 1')
  if (k > 1 and resolve_backend(config) == 'mjx'
      and mjx_impl.resolve_impl(config.data.mjx_impl) == 'warp'):
    raise ValueError(f"data.concurrent_pools={k} with MJX's Warp kernels: they run one pool "
                     f"at a time (set data.concurrent_pools=1 or data.mjx_impl=jax)")
  return k


def builder(config, data_dir: str | pathlib.Path) -> PokeDataset:
  return PokeDataset(config, data_dir=str(data_dir))


def is_complete(data_dir: str | pathlib.Path) -> bool:
  """Whether `data_dir` holds a complete (fully written) poke dataset."""
  return (pathlib.Path(data_dir) / NAME / str(PokeDataset.VERSION) / 'dataset_info.json').is_file()


def check_existing(config, data_dir: pathlib.Path) -> bool:
  """True if a complete dataset of this config exists; raises if one of another does."""
  version_dir = data_dir / NAME / str(PokeDataset.VERSION)
  if not (version_dir / 'dataset_info.json').is_file():
    return False
  meta = version_dir / 'metadata.json'
  stored = json.loads(meta.read_text()).get('config') if meta.is_file() else None
  if stored != config_fingerprint(config):
    raise FileExistsError(f'{version_dir} holds a dataset built with a different config; '
                          f'use another --workdir or delete it')
  return True


def validate(config) -> None:
  """Raises ValueError naming the first problem of a dataset config, before any work."""
  episode_splits(config)
  resolve_backend(config)
  world_lib.num_pools(config.sim)  # Unknown objects.
  render_lib.check_image_size(config.render.height, config.render.width)
  lo, hi = (float(v) for v in config.sim.poke_length)
  if not 0 < lo <= hi:
    raise ValueError(f'sim.poke_length=({lo:g}, {hi:g}) must be (shortest, longest) with '
                     f'0 < shortest <= longest')
  if not 0 <= config.data.no_poke_fraction < 1:
    raise ValueError(f'data.no_poke_fraction={config.data.no_poke_fraction} must be in [0, 1)')
  if config.data.no_poke_distance < 0 or config.data.no_poke_turn < 0:
    raise ValueError(f'data.no_poke_distance={config.data.no_poke_distance} and '
                     f'data.no_poke_turn={config.data.no_poke_turn} must not be negative')
  if not 1 <= config.sim.min_settle_steps <= config.sim.settle_steps:
    raise ValueError(f'sim.min_settle_steps={config.sim.min_settle_steps} and '
                     f'sim.settle_steps={config.sim.settle_steps} must satisfy '
                     f'1 <= min_settle_steps <= settle_steps')
  if config.data.batch_size <= 0:
    raise ValueError(f'data.batch_size={config.data.batch_size} must be positive')
  shard_options(config.data.get('compression', TFDS_COMPRESSION))
  shards.auto_processes(config.data.get('writers', -1))
  concurrent_pools(config)


def generate(config, data_dir: pathlib.Path) -> str:
  """Builds the dataset into `data_dir` unless it is complete; returns a summary: what
  was made, and where the wall time went (`Stats.wall_split`)."""
  data_dir = pathlib.Path(data_dir)
  validate(config)
  with locks.hold(data_dir, 'generate'):
    if check_existing(config, data_dir):
      return f'dataset already complete at {data_dir / NAME}'
    # Leftovers of interrupted runs (no live process holds the lock): TFDS never renamed
    # them, so they are not datasets.
    for stale in (data_dir / NAME).glob('incomplete.*'):
      shutil.rmtree(stale)
    b = builder(config, data_dir)
    start = time.perf_counter()
    try:
      with timing.CompileTime() as compiled:
        b.download_and_prepare()
    except (OSError, RuntimeError) as e:
      if not _disk_full(e):
        raise
      for partial in (data_dir / NAME).glob('incomplete.*'):
        shutil.rmtree(partial, ignore_errors=True)
      raise OSError(f'no space left on the device of {data_dir} while writing the dataset; '
                    f'the partial data is removed') from None
    seconds = time.perf_counter() - start
  total = sum(s.num_examples for s in b.info.splits.values())
  backend = resolve_backend(config)
  if backend == 'mjx':
    impl = mjx_impl.resolve_impl(config.data.mjx_impl)   # Warp's kernels use one device.
    where = f'{impl}, {len(collect.mjx_devices(impl))} device(s)'
  else:
    where = f'{config.data.num_threads or os.cpu_count()} thread(s)'
  return (f'[{backend}, {where}] ' + b.stats.summary(seconds, total) + '\n'
          + b.stats.wall_split(seconds, total, compiled))


def _disk_full(error: BaseException) -> bool:
  """Whether `error` (or an error it came from) says the disk is full: TFDS and
  array_record report it as OSError ENOSPC or as a RuntimeError with the C library's text."""
  while error is not None:
    if getattr(error, 'errno', None) == errno.ENOSPC or 'No space left' in str(error):
      return True
    error = error.__cause__ or error.__context__
  return False


def other_versions(data_dir: str | pathlib.Path) -> list[str]:
  """The versions of complete poke datasets in `data_dir` other than the one this code
  writes and reads (`PokeDataset.VERSION`)."""
  root = pathlib.Path(data_dir) / NAME
  return sorted(d.name for d in root.glob('*.*.*')
                if d.name != str(PokeDataset.VERSION) and (d / 'dataset_info.json').is_file())


def missing_reason(data_dir: str | pathlib.Path, advice: bool = False) -> str:
  """Why `data_dir` holds no dataset this code reads, in a few words (with `advice`,
  what to run)."""
  older = other_versions(data_dir)
  if older:
    return (f'{data_dir} holds poke_dataset version {", ".join(older)}, and this code reads '
            f'{PokeDataset.VERSION}' + (': run generate again' if advice else ''))
  return f'no complete poke dataset in {data_dir}' + (' (run generate first)' if advice else '')


def stored_config(data_dir: str | pathlib.Path):
  """The config a complete dataset in `data_dir` was built with (as a ConfigDict)."""
  meta = pathlib.Path(data_dir) / NAME / str(PokeDataset.VERSION) / 'metadata.json'
  if not meta.is_file():
    raise FileNotFoundError(missing_reason(data_dir, advice=True))
  return ml_collections.ConfigDict(json.loads(json.loads(meta.read_text())['config']))


def stored_config_or_none(source):
  """The config stored with the dataset a data source reads, if it says."""
  try:
    return ml_collections.ConfigDict(json.loads(source.dataset_info.metadata['config']))
  except (AttributeError, KeyError, TypeError):
    return None


def load(data_dir: str | pathlib.Path):
  """Random-access sources of every split: {'train': ..., 'validation': ..., 'test': ...}."""
  return tfds.data_source(NAME, data_dir=str(data_dir))
