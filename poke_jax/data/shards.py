"""A split's array_record shards, encoded, serialized and compressed in worker processes.

  writer = shards.Writer(features, 'group_size:1,zstd:1', processes=8)
  writer.submit(path, columns)       # a shard's examples as one array per feature
  lengths, sizes = writer.finish()   # every shard written (in submission order)
  writer.close()                     # the processes stopped

TFDS's feature encoding and example serialization are Python, and with array_record's
compression one core writes 3,765 pairs/s at 64 x 64 and 832 at 227 x 227
(experiments/results/benchmark_write_cpu.txt). In the simulating process that work is
the dataset's bottleneck at GPU synthesis rates, and it holds the GIL that the
simulation thread needs between its programs. With `processes`
> 0 each shard goes, as one array per feature, to a pool of spawned processes
that write shards side by side; with 0 the caller's thread writes each shard as it comes.
Either way a shard holds what TFDS's own shard writer (`ShardWriter`, with the builder's
`CompressedExampleWriter`) would write: the same features' `encode_example`, the same
`ExampleSerializer`, the same records in the same order. (Byte for byte a record
differs from process to process, with TFDS's writer too: the serialized feature map's
order follows the process's string hashing.)

Spawned processes import the parent's main module, as Python's `multiprocessing` does: a
script that generates a dataset with writer processes keeps its work under
`if __name__ == '__main__':`.
"""

from __future__ import annotations

from concurrent import futures
import contextlib
import multiprocessing
import os
import re
import threading
import time
from typing import Callable

import numpy as np
from array_record.python import array_record_module
from tensorflow_datasets.core import example_serializer
from tensorflow_datasets.core import file_adapters
from tensorflow_datasets.core import writer as writer_lib

ZSTD_LEVELS = range(-5, 23)


def shard_options(compression: str) -> str:
  """array_record's writer options for `data.compression`; ValueError if unknown."""
  kind, _, level = compression.partition(':')
  known = compression in ('snappy', 'uncompressed') or (
      kind == 'zstd' and re.fullmatch(r'-?\d+', level) is not None and int(level) in ZSTD_LEVELS)
  if not known:
    raise ValueError(f'unknown data.compression {compression!r}: choose zstd:LEVEL (LEVEL '
                     f'{ZSTD_LEVELS.start} to {ZSTD_LEVELS.stop - 1}), snappy or uncompressed')
  return f'group_size:1,{compression}'


class CompressedExampleWriter(writer_lib.ExampleWriter):
  """TFDS's array_record `ExampleWriter` (which writes each shard), with the
  shards' compression chosen (`shard_options`): the builder's `_example_writer`, the seam
  TFDS gives for it."""

  def __init__(self, compression: str):
    super().__init__(file_format=file_adapters.FileFormat.ARRAY_RECORD)
    self.options = shard_options(compression)

  def write(self, path, examples):
    writer = array_record_module.ArrayRecordWriter(os.fspath(path), self.options)
    try:
      for _, serialized in examples:
        writer.write(serialized)
    finally:
      writer.close()
    return None   # array_record shards need no record positions (as TFDS's own writer).


def num_rows(columns: dict[str, np.ndarray]) -> int:
  """The examples in `columns` (each feature's array over them)."""
  return len(next(iter(columns.values())))


def write_shard(path: str, columns: dict[str, np.ndarray], features, compression: str
                ) -> tuple[int, int, float]:
  """Writes the examples `columns` (each feature's array over the examples [N, ...]) to
  the shard `path`, row by row, as TFDS's `ShardWriter` writes examples; returns
  (examples, bytes on disk, seconds)."""
  tic = time.perf_counter()
  serializer = example_serializer.ExampleSerializer(features.get_serialized_info())
  num = num_rows(columns)
  serialized = ((None, serializer.serialize_example(features.encode_example(
      {k: v[i] for k, v in columns.items()}))) for i in range(num))
  CompressedExampleWriter(compression).write(path, serialized)
  return num, os.path.getsize(path), time.perf_counter() - tic


_WORKER: dict = {}


@contextlib.contextmanager
def _broken_pool_explained():
  try:
    yield
  except futures.process.BrokenProcessPool:
    raise RuntimeError(
        'a shard writer process ended abruptly: a script that generates a dataset with '
        "data.writers > 0 keeps its work under `if __name__ == '__main__':`, which Python's "
        'spawned processes need (or set data.writers=0 to write in this process)') from None


def _init_worker(features, compression: str) -> None:
  _WORKER.update(features=features, compression=compression)


def _write_in_worker(path: str, columns: dict[str, np.ndarray]) -> tuple[int, int, float]:
  return write_shard(path, columns, _WORKER['features'], _WORKER['compression'])


def auto_processes(requested: int, cpus: int | None = None) -> int:
  """`data.writers`: -1 (auto) is half the cores, at most 8, on machines of 8 cores or
  more, and none (the writing thread itself) below: on fewer cores the processes would
  take the simulation's."""
  cpus = cpus or os.cpu_count() or 1
  if requested < -1:
    raise ValueError(f'data.writers={requested}: give -1 (auto), 0 (this process) or a '
                     f'number of processes')
  if requested == -1:
    return min(8, cpus // 2) if cpus >= 8 else 0
  return requested


class Writer:
  """Writes shards in `processes` spawned processes (0: in the calling thread), at most
  `2 * processes` shards waiting for one. `on_written(examples)` is called as each shard
  is done. `busy_s` sums the seconds spent writing shards (over the processes)."""

  def __init__(self, features, compression: str, processes: int,
               on_written: Callable[[int], None] = lambda n: None):
    shard_options(compression)   # Raises on an unknown compression before any work.
    self._features, self._compression = features, compression
    self._on_written = on_written
    self._done: list = []
    self.busy_s = 0.0
    self._lock = threading.Lock()
    self._pool = None
    if processes > 0:
      # Spawned, not forked: the parent runs JAX's and XLA's threads, which fork does not
      # carry over safely.
      self._pool = futures.ProcessPoolExecutor(
          processes, mp_context=multiprocessing.get_context('spawn'),
          initializer=_init_worker, initargs=(features, compression))
      self._slots = threading.BoundedSemaphore(2 * processes)
      for _ in range(processes):   # Each starts a process (as it imports its modules, the
        self._pool.submit(int)     # simulation compiles), not each first shard.

  def _record(self, result: tuple[int, int, float]) -> None:
    with self._lock:
      self.busy_s += result[2]
    self._on_written(result[0])

  def submit(self, path, columns: dict[str, np.ndarray]) -> None:
    """Writes (or queues) the shard `path` of the examples `columns` (each feature's
    array over them, in order); blocks while the queue is full."""
    with _broken_pool_explained():
      self._submit(path, columns)

  def _submit(self, path, columns: dict[str, np.ndarray]) -> None:
    if self._pool is None:
      result = write_shard(os.fspath(path), columns, self._features, self._compression)
      self._record(result)
      self._done.append(result)
      return
    self._slots.acquire()
    try:
      future = self._pool.submit(_write_in_worker, os.fspath(path), columns)
    except BaseException:
      self._slots.release()
      raise
    future.add_done_callback(lambda f: self._slots.release())
    future.add_done_callback(lambda f: f.exception() is None and self._record(f.result()))
    self._done.append(future)

  def finish(self) -> tuple[list[int], list[int]]:
    """Waits for every shard; returns their example counts and byte sizes, in order.
    A shard's error is raised here (`close` then drops the shards not yet started)."""
    with _broken_pool_explained():
      results = [r if isinstance(r, tuple) else r.result() for r in self._done]
    return [r[0] for r in results], [r[1] for r in results]

  def close(self) -> None:
    """Stops the processes; queued shards not yet started are dropped."""
    if self._pool is not None:
      self._pool.shutdown(wait=True, cancel_futures=True)
      self._pool = None
