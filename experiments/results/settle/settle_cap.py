"""Which objects keep a poke settling to the step cap: the collector's pokes on the C
engine (the same schedule, rest test and cap as MJX), per object pool, with the objects
still moving when a poke's world reaches `sim.settle_steps`.

  python experiments/results/settle/settle_cap.py [EPISODES_PER_POOL]

A batch of MJX worlds steps until its slowest world is done, so the share of pokes that
run to the cap, not their mean, sets a large batch's length.
"""
import collections
import sys

import numpy as np

from poke_jax.configs import default
from poke_jax.data import collect
from poke_jax.sim import world as world_lib


def main(episodes: int):
  config = default.get_config()
  sim = config.sim
  cap = sim.descend_steps + sim.push_steps + sim.lift_steps + sim.settle_steps
  for pool in range(world_lib.num_pools(sim)):
    c = collect.Collector(config, pool, 'mujoco')
    world, backend = c.world, c.backend
    steps, capped_by = [], collections.Counter()
    present = collections.Counter()
    real_poke = backend.poke

    def poke(state, actions, skip, *placing):
      new = real_poke(state, actions, skip, *placing)
      poked = ~np.asarray(skip)
      n = new.num_steps[poked]
      steps.append(n)
      v = new.qvel[:, world.dof_adr[:, None] + np.arange(6)]          # [B, N, 6]
      moving = ((np.linalg.norm(v[..., :3], axis=-1) > sim.rest_speed)
                | (np.linalg.norm(v[..., 3:], axis=-1) > sim.rest_angular_speed))
      moving &= new.object_mask
      for b in np.nonzero(poked)[0]:
        for i in np.nonzero(new.object_mask[b])[0]:
          present[world.object_names[i]] += 1
        if new.num_steps[b] >= cap:
          names = [world.object_names[i] for i in np.nonzero(moving[b])[0]]
          capped_by[', '.join(names) or '(none moving at the cap)'] += 1
      return new

    backend.poke = poke
    ids = world_lib.num_pools(sim) * np.arange(episodes) + pool
    for _ in c.episodes(ids):
      pass
    n = np.concatenate(steps)
    print(f'pool {pool} ({", ".join(world.object_names)}): {len(n)} pokes, steps mean '
          f'{n.mean():.1f}, median {np.median(n):.0f}, at the cap ({cap}) '
          f'{100 * np.mean(n >= cap):.1f}%')
    for names, count in capped_by.most_common():
      print(f'  still moving at the cap: {names}: {count} pokes '
            f'({100 * count / len(n):.1f}% of the pool\'s pokes)')
    print('  pokes with each object present: '
          + ', '.join(f'{k} {v}' for k, v in sorted(present.items())))


if __name__ == '__main__':
  main(int(sys.argv[1]) if len(sys.argv) > 1 else 512)
