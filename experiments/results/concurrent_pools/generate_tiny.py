"""The 300 pairs of `shard_writers/generate_tiny.py` (tiny config, two object pools, C
engine, batches of 8 episodes), written in the writing thread, its pools simulated POOLS
side by side (`data.concurrent_pools`; 0: leave the config's own):

  python experiments/results/concurrent_pools/generate_tiny.py OUT_DIR POOLS
"""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / 'shard_writers'))
import generate_tiny  # pylint: disable=g-import-not-at-top,wrong-import-position

if __name__ == '__main__':
  out, pools = sys.argv[1], int(sys.argv[2])
  c = generate_tiny.tiny_config(writers=0)
  if pools and 'concurrent_pools' in c.data:
    c.data.concurrent_pools = pools
  generate_tiny.run(c, out)
