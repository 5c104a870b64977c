"""Throughput benchmarks, printed as `name: value unit` lines (never asserted in tests).

  python -m poke_jax.experiments.benchmark --only world --batch 64 \
      [--config=poke_jax/configs/default.py:VARIANT] [--repeats 3]

world: physics steps/s (MJX steps of all worlds in a batch, inside `jit(vmap(poke))`),
pokes/s, and rendered images/s (`jit(vmap(render))`), on whatever device JAX picked.
Compile time is reported separately and excluded from the rates.
"""

from __future__ import annotations

import time

import jax
import numpy as np
from absl import flags

from poke_jax.experiments import cli
from poke_jax.sim import probes
from poke_jax.sim import world as world_lib

BENCHMARKS = ('world',)

cli.define_flags()
flags.DEFINE_enum('only', 'world', BENCHMARKS, 'Which benchmark to run.')
flags.DEFINE_integer('batch', 64, 'Worlds per batch.')
flags.DEFINE_integer('repeats', 3, 'Timed repetitions (after one compile run).')
flags.DEFINE_integer('pool', 0, 'Object pool of the config to compile.')
FLAGS = flags.FLAGS


def _timed(fn, *args):
  start = time.perf_counter()
  out = jax.block_until_ready(fn(*args))
  return out, time.perf_counter() - start


def benchmark_world(config, batch: int, repeats: int, pool: int = 0) -> dict[str, float]:
  """Times reset, poke and render for `batch` worlds; returns the measured rates."""
  world = world_lib.PokeWorld(config.sim, config.render, pool)
  fns = probes.batched(world)
  reset, poke, render = fns['reset'], fns['poke'], fns['render']
  keys = jax.random.split(jax.random.key(config.seed), batch)
  state, t_reset_compile = _timed(reset, keys)
  action = fns['random_pokes'](state, keys[0])
  _, t_poke_compile = _timed(poke, state, action)
  _, t_render_compile = _timed(render, state)
  poke_times, steps, render_times = [], 0, []
  for r in range(repeats):
    action = fns['random_pokes'](state, jax.random.key(r + 1))
    state, t = _timed(poke, state, action)
    poke_times.append(t)
    steps += int(np.sum(state.num_steps))
    _, t = _timed(render, state)
    render_times.append(t)
  poke_time, render_time = sum(poke_times), sum(render_times)
  return {
      'batch': batch,
      'devices': str(jax.devices()[0].platform),
      'first_call_s incl. compile (reset, poke, render)': (t_reset_compile, t_poke_compile, t_render_compile),
      'physics_steps_per_s': steps / poke_time,
      'pokes_per_s': batch * repeats / poke_time,
      'images_per_s': batch * repeats / render_time,
      'mean_steps_per_poke': steps / (batch * repeats),
  }


def main(argv):
  del argv
  if FLAGS.batch <= 0 or FLAGS.repeats <= 0:
    raise cli.UserError('--batch and --repeats must be positive')
  config = FLAGS.config
  print(f'world benchmark: variant={config.variant} pool={FLAGS.pool} batch={FLAGS.batch} '
        f'image={config.render.height}x{config.render.width} device={jax.devices()[0]}')
  for name, value in benchmark_world(config, FLAGS.batch, FLAGS.repeats, FLAGS.pool).items():
    if isinstance(value, float):
      value = f'{value:,.1f}'
    elif isinstance(value, tuple):
      value = ', '.join(f'{v:.1f}' for v in value)
    print(f'{name}: {value}')


if __name__ == '__main__':
  cli.run(main)
