"""300 pairs of the tiny config with two object pools on the C engine, 37 pairs a shard
(10 shards), written by `data.writers` WRITERS (-1: the config's default):

  python experiments/results/shard_writers/generate_tiny.py OUT_DIR WRITERS
"""

import sys
import time

from poke_jax.configs import default
from poke_jax.data import dataset


def tiny_config(writers: int):
  """The tiny config's 300 pairs, two object pools, batches of 8 episodes, on the C engine,
  with `writers` writer processes (-1: the config's default)."""
  c = default.get_config('tiny')
  with c.unlocked():
    c.data.backend = 'mujoco'
    c.data.num_pokes = 300
    c.sim.pool_size = 2
    c.data.batch_size = 8
    if writers >= 0:
      c.data.writers = writers
  return c


def run(c, out: str) -> None:
  t = time.perf_counter()
  print(dataset.generate(c, out))
  print('wall', time.perf_counter() - t)


if __name__ == '__main__':   # Writer processes are spawned: they import this module.
  out, writers = sys.argv[1], int(sys.argv[2])
  c = tiny_config(writers)
  dataset.SHARD_BYTES = 37 * 2 * 3 * c.render.height * c.render.width
  run(c, out)
