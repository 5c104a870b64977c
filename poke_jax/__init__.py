"""poke_jax: Learning to Poke by Poking, in simulation, with MuJoCo/MJX, JAX and Flax."""

import os as _os

# XLA's CPU runtime (jaxlib 0.10) can wedge forever on MJX's batched while loops at batch
# sizes above ~16 (every worker thread parked, 0% CPU) with its concurrency-optimized
# scheduler; the default scheduler runs them. Must be set before JAX starts its backend.
_FLAG = '--xla_cpu_enable_concurrency_optimized_scheduler=false'
if 'xla_cpu_enable_concurrency_optimized_scheduler' not in _os.environ.get('XLA_FLAGS', ''):
  _os.environ['XLA_FLAGS'] = (_os.environ.get('XLA_FLAGS', '') + ' ' + _FLAG).strip()
