"""Per-step cost of the batch loop's parts on the CPU (tiny world, B worlds, JAX kernels): 100 steps
of each variant in one jitted loop from the start of a random poke, after one compile run.

  python experiments/results/synthesis_loop/loop_parts.py [B=8] [VARIANT=tiny]
"""
import sys, time, jax, jax.numpy as jnp, numpy as np
from poke_jax.configs import default
from poke_jax.sim import worlds, batched
from poke_jax.sim import world as wl
B = int(sys.argv[1]) if len(sys.argv) > 1 else 8
variant = sys.argv[2] if len(sys.argv) > 2 else 'tiny'
cfg = default.get_config(variant)
w = worlds.make(cfg.sim, cfg.render, 0, 'jax')
f = batched.jitted(w)
s = f['reset'](jax.random.split(jax.random.key(0), B))
a = f['random_pokes'](s, jax.random.key(1))
N = 100
data0, busy, drive = w._poke_program(s, a)
def timeit(name, fn):
  fn = jax.jit(fn); jax.block_until_ready(fn(data0)); t = time.perf_counter(); jax.block_until_ready(fn(data0)); dt = time.perf_counter() - t
  print(f'{name}: {1e3*dt/N:.2f} ms/step', flush=True)
step = w._step_batch
steps0 = jnp.zeros(B, jnp.int32)
timeit('step alone', lambda d: jax.lax.fori_loop(0, N, lambda _, d: step(d), d))
timeit('step+drive', lambda d: jax.lax.fori_loop(0, N, lambda i, d: step(drive(d, steps0 + i)), d))
def hold_loop(d):
  def body(i, c):
    d, st = c
    new = step(d)
    act = busy(new, st)
    return wl.where_fields(act, new, d, wl.STATE_FIELDS), st + act
  return jax.lax.fori_loop(0, N, body, (d, steps0))
timeit('step+busy+hold', hold_loop)
def full(d):
  def body(i, c):
    d, st, act = c
    new = step(drive(d, st))
    d = wl.where_fields(act, new, d, wl.STATE_FIELDS); st = st + act
    return d, st, busy(d, st)
  return jax.lax.fori_loop(0, N, body, (d, steps0, busy(d, steps0)))
timeit('full body (fori)', full)
cfgs = w.config
p1, p2 = jax.vmap(wl.poke_endpoints)(a)
targets = jax.vmap(lambda x, y: wl.finger_targets(cfgs, x, y))(p1, p2)
n = targets.shape[1]
def drive_ctrl(d, i):
  target = jnp.take_along_axis(targets, jnp.minimum(i, n - 1)[:, None, None], 1)[:, 0]
  return d.replace(ctrl=jnp.where((i < n)[:, None], target.astype(d.ctrl.dtype), d.ctrl))
timeit('step+ctrl only', lambda d: jax.lax.fori_loop(0, N, lambda i, d: step(drive_ctrl(d, steps0 + i)), d))
retract = w._retracted(B)
mask = s.object_mask
def drive_pin(d, i):
  return wl.where_fields(i == n, w._pin(d, mask, retract), d, wl.PIN_FIELDS)
timeit('step+pin only', lambda d: jax.lax.fori_loop(0, N, lambda i, d: step(drive_pin(d, steps0 + i)), d))
timeit('step alone again', lambda d: jax.lax.fori_loop(0, N, lambda _, d: step(d), d))
