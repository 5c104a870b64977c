"""Measures the world's physics and renderer figures reported for issue 2.

  python experiments/measure_world.py [--variant tiny|default] [--batch 16]

Prints: mean/median direction error of central pokes and how far objects moved, yaw
change of central vs off-centre pokes, the largest motion caused by missing pokes, and the
renderer's agreement with MuJoCo's C ray caster (same geom fraction, distance error).
"""

import argparse

import jax
import numpy as np

from poke_jax.configs import default
from poke_jax.sim import batched
from poke_jax.sim import probes
from poke_jax.sim import render as render_lib
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds


def mj_ray_agreement(world, qpos_batch, size):
  """Fraction of pixels where our renderer and mj_multiRay hit the same geom, and the
  distance errors where they do."""
  renderer = render_lib.Renderer(world.mj_model, 'kinect', size, size)
  render = jax.jit(renderer)
  same = total = 0
  errors = []
  for qpos in qpos_batch:
    ours, ours_dist, geom, dist = probes.renderer_vs_mj_ray(world, renderer, qpos, render)
    same += np.sum(ours == geom)
    total += len(geom)
    both = (ours == geom) & (geom >= 0)
    errors.append(np.abs(ours_dist[both] - dist[both]))
  return same / total, np.concatenate(errors)


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('--variant', default='tiny')
  parser.add_argument('--batch', type=int, default=16)
  args = parser.parse_args()
  config = default.get_config(args.variant)
  rng = np.random.default_rng(0)
  b = args.batch
  pools = range(world_lib.num_pools(config.sim))
  errors, moved, central, off, shift = [], [], [], [], []
  for pool in pools:
    world = worlds.make(config.sim, config.render, pool)
    fns = batched.jitted(world)
    slots = np.arange(b) % world.num_slots
    e, m = probes.central_pokes(world, fns, slots, rng)
    errors.append(e), moved.append(m)
    # The most elongated object of the pool (largest footprint radius) for turning.
    slot = int(np.argmax(world.object_radius))
    c, o = probes.off_centre_pokes(world, fns, slot, b, 0.6 * world.object_radius[slot], rng)
    central.append(c), off.append(o)
    s, _ = probes.missing_pokes(world, fns, (0, 1), b, rng)
    shift.append(s)
    print(f'pool {pool} {world.object_names}: direction error {e.mean():.1f} deg, '
          f'turn central {c.mean():.3f} rad vs off-centre {o.mean():.3f} rad '
          f'({world.object_names[slot]}), miss shift {s.max() * 1e3:.3f} mm', flush=True)
    if pool == 0:
      state = fns['reset'](jax.random.split(jax.random.key(0), 4))
      for size in (64, 227):
        frac, err = mj_ray_agreement(world, np.asarray(state.data.qpos), size)
        print(f'renderer vs mj_multiRay at {size}x{size}: same geom on {100 * frac:.2f}% of '
              f'pixels, distance error median {np.median(err) * 1e3:.4f} mm, '
              f'max {err.max() * 1e3:.4f} mm')
  e, m = np.concatenate(errors), np.concatenate(moved)
  print(f'central pokes ({len(e)}): direction error mean {e.mean():.1f} deg, median '
        f'{np.median(e):.1f} deg; moved {m.mean() * 100:.1f} cm on average, '
        f'{np.mean(m < 0.01) * 100:.0f}% under 1 cm')
  print(f'off-centre vs central yaw change: {np.concatenate(off).mean():.3f} vs '
        f'{np.concatenate(central).mean():.3f} rad')
  print(f'missing pokes ({len(np.concatenate(shift))}): largest object shift '
        f'{np.concatenate(shift).max() * 1e3:.3f} mm')


if __name__ == '__main__':
  main()
