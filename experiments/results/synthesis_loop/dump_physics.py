"""A world's physics through the batch functions, saved for comparing two versions of the
code bit for bit: a reset of 6 worlds of `VARIANT` (default tiny), two random pokes and a
poke-or-place call (every third world placed again), pool 0.

  SPC=K python experiments/results/synthesis_loop/dump_physics.py OUT.npz IMPL [VARIANT]

IMPL is MJX's kernels (jax or warp; warp runs on the CPU too), SPC sets
`sim.steps_per_check` (0: the device's default; unset where the code has no such option,
SPC=0). Run it once with each version of `poke_jax` on PYTHONPATH, then compare:

  python -c "import numpy as np; a, b = np.load('A.npz'), np.load('B.npz');
             print({k: bool(np.array_equal(a[k], b[k])) for k in a})"
"""
import os
import sys

import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.configs import default
from poke_jax.sim import batched
from poke_jax.sim import worlds

impl = sys.argv[2]
variant = sys.argv[3] if len(sys.argv) > 3 else 'tiny'
cfg = default.get_config(variant)
if 'steps_per_check' in cfg.sim:
  cfg.sim.steps_per_check = int(os.environ.get('SPC', '0'))
w = worlds.make(cfg.sim, cfg.render, 0, impl)
f = batched.jitted(w)
B = 6
keys = jax.random.split(jax.random.key(3), B)
s = f['reset'](keys)
out = {}
for r in range(2):
  a = f['random_pokes'](s, jax.random.key(r + 10))
  s = f['poke'](s, a)
  out.update({f'p{r}_qpos': s.data.qpos, f'p{r}_qvel': s.data.qvel, f'p{r}_n': s.num_steps,
              f'p{r}_gx': s.data.geom_xpos})
a = f['random_pokes'](s, jax.random.key(99))
place = jnp.arange(B) % 3 == 0
xy, yaw, _ = jax.vmap(lambda q, k: w.jittered_layout(q, k, 0.01, 0.1))(s.data.qpos, keys)
s = f['poke_or_place'](s, a, place, xy, yaw)
out.update(pp_qpos=s.data.qpos, pp_qvel=s.data.qvel, pp_n=s.num_steps, pp_gx=s.data.geom_xpos)
np.savez(sys.argv[1], **{k: np.asarray(v) for k, v in out.items()})
print({k: np.asarray(v).tolist() for k, v in out.items() if k.endswith('_n')})
