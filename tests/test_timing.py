"""JAX's compilation time, measured from its monitoring events (`poke_jax.timing`)."""

import threading

import jax
import jax.numpy as jnp

from poke_jax import timing


def test_union_of_spans_counts_overlaps_once():
  assert timing.union_seconds([(0, 2), (1, 3), (5, 6), (5.5, 5.8)]) == 4
  assert timing.union_seconds([(4, 5), (0, 10)]) == 10
  assert timing.union_seconds([]) == 0


def test_compile_time_counts_the_programs_made_inside_it():
  f = jax.jit(lambda x: jnp.cos(x) * 3 + x)
  x = jnp.arange(7.0)
  with timing.CompileTime() as made:
    f(x).block_until_ready()
  assert made.programs == 1 and made.seconds > 0
  assert 'making 1 program(s)' in made.describe()
  with timing.CompileTime() as again:      # Compiled already: nothing traced or compiled.
    f(x).block_until_ready()
  assert again.programs == 0 and again.seconds == 0
  f(jnp.arange(3.0))                       # After the context: not recorded.
  assert made.programs == 1


def test_compile_time_counts_programs_made_in_another_thread():
  """Data generation compiles in its simulation thread; the main thread's CompileTime
  sees it."""
  f = jax.jit(lambda x: jnp.tanh(x) - 2 * x)
  x = jnp.arange(5.0)
  with timing.CompileTime() as made:
    worker = threading.Thread(target=lambda: f(x).block_until_ready())
    worker.start()
    worker.join()
  assert made.programs == 1 and made.seconds > 0
