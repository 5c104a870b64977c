"""Iterators that run ahead in a background thread.

The host overlaps producing items with consuming them: the data generation simulates
and renders the next batch of pokes while TFDS encodes and serializes the examples of the
last one, and the trainer reads the next batches while the devices run steps. MuJoCo's
rollouts and XLA's programs release the GIL while they run, so the two sides overlap
there; the Python loops on either side take turns.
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
  """Iterates `items` in a daemon thread, in their order, with at most `depth` items
  waiting for the consumer (and one more in the making). An exception of `items` is raised
  by the `next` that reaches it; `close` stops the producer after the item it is making,
  closes `items` and waits for the thread."""

  def __init__(self, items: Iterable[T], depth: int = 1):
    if depth < 1:
      raise ValueError(f'prefetch depth {depth} must be at least 1')
    self._queue = queue.Queue(maxsize=depth)
    self._stop = threading.Event()
    self._done = False

    def work():
      it = iter(items)
      try:
        while not self._stop.is_set():
          try:
            item = next(it)
          except StopIteration:
            item = _END
          except BaseException as e:  # pylint: disable=broad-except
            item = _Raised(e)           # Raised by __next__ instead of hanging it.
          while not self._stop.is_set():  # A put that a close cannot leave blocked.
            try:
              self._queue.put(item, timeout=0.1)
              break
            except queue.Full:
              pass
          if item is _END or isinstance(item, _Raised):
            return
      finally:
        getattr(it, 'close', lambda: None)()   # A generator's own cleanup, in its thread.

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

  def close(self, timeout: float = 60.0) -> None:
    """Stops the producer, drops what it made and waits (up to `timeout` seconds) for it
    to finish the item it is making."""
    self._stop.set()
    self._done = True
    try:
      while True:
        self._queue.get_nowait()
    except queue.Empty:
      pass
    self._thread.join(timeout)

  @property
  def running(self) -> bool:
    """Whether the producer's thread is alive."""
    return self._thread.is_alive()
