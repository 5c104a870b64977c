"""Iterators that run ahead in a background thread.

The host overlaps producing items with consuming them: the data generation simulates
and renders the next batch of pokes while the dataset writer serializes the last one,
and the trainer reads the next batches while the devices run steps. The heavy parts of
producing (MuJoCo's rollouts, XLA's programs, numpy) release the GIL, so the two sides
run on separate cores.
"""

from __future__ import annotations

import queue
import threading
from typing import Iterable, Iterator, TypeVar

T = TypeVar('T')

_END = object()


class _Raised:
  """An exception of the producer, carried to the consumer."""

  def __init__(self, error: BaseException):
    self.error = error


class Background(Iterator[T]):
  """Iterates `items` in a daemon thread at most `depth` items ahead of the consumer, in
  their order. An exception of `items` is raised by the `next` that reaches it; `close`
  stops the producer before its next item."""

  def __init__(self, items: Iterable[T], depth: int = 1):
    if depth < 1:
      raise ValueError(f'prefetch depth {depth} must be at least 1')
    self._queue = queue.Queue(maxsize=depth)
    self._stop = threading.Event()
    self._done = False

    def work():
      it = iter(items)
      while not self._stop.is_set():
        try:
          item = next(it)
        except StopIteration:
          item = _END
        except BaseException as e:  # pylint: disable=broad-except
          item = _Raised(e)           # Raised by __next__ instead of hanging it.
        self._queue.put(item)
        if item is _END or isinstance(item, _Raised):
          return

    self._thread = threading.Thread(target=work, daemon=True)
    self._thread.start()

  def __next__(self) -> T:
    if self._done:
      raise StopIteration
    item = self._queue.get()
    if item is _END:
      self._done = True
      raise StopIteration
    if isinstance(item, _Raised):
      self._done = True
      raise item.error
    return item

  def close(self) -> None:
    """Stops the producer (after the item it is making) and drops what it made."""
    self._stop.set()
    self._done = True
    try:
      while True:
        self._queue.get_nowait()
    except queue.Empty:
      pass
