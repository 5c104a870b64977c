"""Seconds to compile the dataset renderer of each object pool, per batch of worlds.

  python experiments/render_compile.py [--variant gpu] [--pools 0,1] [--batches 834,832,1024] \
      [--limit 120]

`generate` jits one renderer per pool (`collect.Collector`) for the pool's batch of worlds.
Each (pool, batch) is lowered and compiled in a fresh process without the persistent
compilation cache, so that no earlier compile helps it, and is ended after --limit
seconds: one line each, with the seconds, `over LIMIT s` or the error (exit 1 if a
compile failed). For compiles that stall on one accelerator and not on another.
--autotune_level 4 (XLA's default) compiles the renderer with the GPU autotuner on, which
`render.COMPILER_OPTIONS` turns off.
"""

import argparse
import os
import subprocess
import sys
import time

from poke_jax.configs import default

_CHILD = '''
import sys, time
import jax, jax.numpy as jnp
from poke_jax.configs import default
from poke_jax.data import collect
from poke_jax.sim import render
variant, pool, batch, level = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
if level:
  render.COMPILER_OPTIONS = {'xla_gpu_autotune_level': int(level)}
config = default.get_config(variant)
with config.unlocked():
  config.data.backend = 'mujoco'
c = collect.Collector(config, pool, 'mujoco')
n = c.world.mj_model.ngeom
keys = jax.random.split(jax.random.key(0), batch)
args = (jnp.zeros((batch, n, 3)), jnp.broadcast_to(jnp.eye(3), (batch, n, 3, 3)), keys, keys)
tic = time.perf_counter()
lowered = c._render.lower(*args)
low = time.perf_counter() - tic
lowered.compile()
m = c.world.mj_model
print(f'lowered {low:.1f} s, compiled {time.perf_counter() - tic - low:.1f} s, {n} geoms '
      f'({int((m.geom_type == 7).sum())} mesh geoms, {m.nmeshface} triangles)', flush=True)
'''


def _ints(text: str) -> list[int]:
  try:
    values = [int(v) for v in text.split(',')]
  except ValueError:
    raise argparse.ArgumentTypeError(f'{text!r} is not a comma-separated list of integers')
  if min(values) < 0:
    raise argparse.ArgumentTypeError(f'{text!r} has a negative value')
  return values


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('--variant', default='gpu')
  parser.add_argument('--pools', type=_ints, default='0,1')
  parser.add_argument('--batches', type=_ints, default='834,832,1024')
  parser.add_argument('--limit', type=float, default=120.0)
  parser.add_argument('--autotune_level', type=int, choices=range(5),
                      help="XLA's GPU autotuner level for the renderer (default: the one "
                           '`render.COMPILER_OPTIONS` sets; 4 is XLA\'s own default)')
  args = parser.parse_args()
  try:
    default.get_config(args.variant)
  except ValueError as e:
    parser.error(str(e))
  if min(args.batches) < 1:
    parser.error(f'--batches: a batch of worlds has at least 1 world, not {min(args.batches)}')
  failed = False
  env = {k: v for k, v in os.environ.items() if k != 'JAX_COMPILATION_CACHE_DIR'}
  for pool in args.pools:
    for batch in args.batches:
      tic = time.perf_counter()
      try:
        out = subprocess.run([sys.executable, '-c', _CHILD, args.variant, str(pool), str(batch),
                              '' if args.autotune_level is None else str(args.autotune_level)],
                             capture_output=True, text=True, timeout=args.limit, env=env)
        what = (out.stdout.strip().splitlines() or [''])[-1] if out.returncode == 0 else \
            f'failed: {(out.stderr.strip().splitlines() or [""])[-1]}'
        failed |= out.returncode != 0
      except subprocess.TimeoutExpired:
        what = f'over {args.limit:.0f} s'
      print(f'pool {pool} batch {batch}: {what} ({time.perf_counter() - tic:.1f} s in all)',
            flush=True)
  sys.exit(1 if failed else 0)


if __name__ == '__main__':
  main()
