"""300 pairs of the tiny config with two object pools on the C engine, batches of 8
episodes, its pools simulated POOLS side by side (`data.concurrent_pools`; 0: the config's
default, one at a time on a CPU):

  python experiments/results/concurrent_pools/generate_tiny.py OUT_DIR POOLS
"""

import sys
import time

from poke_jax.configs import default
from poke_jax.data import dataset

if __name__ == '__main__':
  out, pools = sys.argv[1], int(sys.argv[2])
  c = default.get_config('tiny')
  with c.unlocked():
    c.data.backend = 'mujoco'
    c.data.num_pokes = 300
    c.sim.pool_size = 2
    c.data.batch_size = 8
    c.data.writers = 0
    if 'concurrent_pools' in c.data:
      c.data.concurrent_pools = pools
  t = time.perf_counter()
  print(dataset.generate(c, out))
  print('wall', time.perf_counter() - t)
