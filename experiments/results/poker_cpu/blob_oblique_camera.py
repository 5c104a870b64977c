"""The blob baseline on a run's task sets, seen from the oblique Kinect view.

  python experiments/results/poker_cpu/blob_oblique_camera.py WORKDIR OUT [EPISODES]

Loads WORKDIR's config and checkpoint (blob uses no model: the parameters only satisfy
the evaluation's interface), switches `render.camera` to `kinect_oblique` and evaluates
blob on near, far and single with EPISODES tasks a suite (default 32), the same tasks as
`evaluate` with that `eval.num_episodes`.
"""
import sys

from poke_jax.configs import default
from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import runner

workdir, out = sys.argv[1], sys.argv[2]
n = int(sys.argv[3]) if len(sys.argv) > 3 else 32
config = runner.with_eval_section(checkpoints.load_config(workdir), default.get_config())
with config.unlocked():
  config.render.camera = 'kinect_oblique'
params, _ = checkpoints.load_params(config, workdir)
runner.evaluate(config, params, out, ('near', 'far', 'single'), ('blob',), n)
