"""Runs of a finished 2-D study with one shared trunk (`model.split_trunk=False`),
evaluated with the current config's poke reach.

  python experiments/results/sim_study_cpu/shared_trunk/reach_check.py STUDY_DIR RUN[,RUN...] [EPISODES]

Greedy with each run's parameters and blob on the `sim2d_cpu` config's `far` and `near`
tasks (eval.seed 0), as in design_choices.md's "a force at a point".
"""

import sys

from poke_jax.configs import default
from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import runner

config = default.get_config('sim2d_cpu')
with config.unlocked():
  config.model.split_trunk = False
study, runs = sys.argv[1], sys.argv[2].split(',')
episodes = int(sys.argv[3]) if len(sys.argv) > 3 else 64
models = {n: checkpoints.load_params(config, f'{study}/runs/{n}')[0] for n in runs}
runner.evaluate_models(config, models, None, ['far', 'near'], ['greedy', 'blob'], episodes)
