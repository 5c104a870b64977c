"""Trajectories of oracle, greedy, random and blob on 3 `near` and 3 `far` tasks of the
tiny config (untrained model), with each planner's wall time from a cold start:

  python experiments/results/episode_loop/trajectories.py OUT.npz CACHE_DIR

Run from a checkout's root (with PYTHONPATH=. so that it imports that checkout), once
per version of the episode code, each with a fresh CACHE_DIR; `compare.py` sets two
outputs side by side.
"""

import sys
import time

import jax
import numpy as np

jax.config.update('jax_compilation_cache_dir', sys.argv[2])
jax.config.update('jax_persistent_cache_min_compile_time_secs', 1.0)

from poke_jax.configs import default  # pylint: disable=g-import-not-at-top,wrong-import-position
from poke_jax.evaluation import runner  # pylint: disable=g-import-not-at-top,wrong-import-position
from poke_jax.planning import episodes, planners  # pylint: disable=g-import-not-at-top,wrong-import-position

config = default.get_config('tiny')
params = planners.dummy_params(config)
out, start = {}, time.time()
for suite in ('near', 'far'):
  world, tasks = runner.suite_tasks(config, suite, 3)
  for name in ('oracle', 'greedy', 'random', 'blob'):
    for k, v in episodes.run(world, name, config, params, tasks, seed=0).items():
      out[f'{suite}/{name}/{k}'] = np.asarray(v)
    print(f'{suite} {name}: done at {time.time() - start:.1f} s', flush=True)
np.savez_compressed(sys.argv[1], **out)
