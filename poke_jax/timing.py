"""How long JAX spends compiling, from its own monitoring events.

A stage that compiles its programs as it goes (data generation compiles each object
pool's programs at its first batch) mixes compilation with the work it times. JAX records
when it traces a function, lowers it to MLIR and compiles it (or reads it from the
persistent compilation cache); `CompileTime` collects those spans while it is open.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Iterable

from jax import monitoring

# The stages of making a program: tracing to a jaxpr, lowering it, and XLA's compilation
# (which includes the persistent compilation cache's lookup, and its write on a miss).
_TRACE = '/jax/core/compile/jaxpr_trace_duration'
_LOWER = '/jax/core/compile/jaxpr_to_mlir_module_duration'
_COMPILE = '/jax/core/compile/backend_compile_duration'
EVENTS = (_TRACE, _LOWER, _COMPILE)
_CACHE_HIT = '/jax/compilation_cache/cache_hits'


def union_seconds(spans: Iterable[tuple[float, float]]) -> float:
  """The length of the union of the intervals [(start, end)]: nested and overlapping
  spans (a compilation inside a trace, programs compiled at once in two threads) count
  once."""
  total, reach = 0.0, float('-inf')
  for start, end in sorted(spans):
    if end > reach:
      total += end - max(start, reach)
      reach = end
  return total


class CompileTime:
  """Context manager recording, in every thread, the spans of JAX's tracing, lowering and
  compilation while it is open: `seconds` (their union, wall time during which some
  program was being made), `programs` (XLA compilations asked for) and `cache_hits`
  (those the persistent compilation cache answered)."""

  def __init__(self):
    self._spans: list[tuple[float, float]] = []
    self._lock = threading.Lock()
    self.programs = self.cache_hits = 0

  def _span(self, event: str, start: float, end: float, **kwargs) -> None:
    del kwargs
    if event in EVENTS:
      with self._lock:
        self._spans.append((start, end))
        self.programs += event == _COMPILE

  def _event(self, event: str, **kwargs) -> None:
    del kwargs
    if event == _CACHE_HIT:
      with self._lock:
        self.cache_hits += 1

  def __enter__(self) -> CompileTime:
    monitoring.register_event_time_span_listener(self._span)
    monitoring.register_event_listener(self._event)
    return self

  def __exit__(self, *exc) -> None:
    # Gone already where someone cleared JAX's listeners: nothing to remove, and the
    # exception that may be leaving the block stays the one raised.
    with contextlib.suppress(AssertionError, ValueError):
      monitoring.unregister_event_time_span_listener(self._span)
    with contextlib.suppress(AssertionError, ValueError):
      monitoring.unregister_event_listener(self._event)

  @property
  def seconds(self) -> float:
    with self._lock:
      return union_seconds(self._spans)

  def describe(self) -> str:
    """'S s making N program(s) (H from the persistent cache)': traced, lowered and
    compiled, or read from the cache."""
    hits = f' ({self.cache_hits} from the persistent cache)' if self.cache_hits else ''
    return f'{self.seconds:.1f} s making {self.programs} program(s){hits}'

