"""Shared fixtures: one tiny world and its jitted, vmapped functions, compiled once.

XLA compiles of MJX code take tens of seconds on a CPU, so every test that runs the world
uses the session-scoped functions below with one batch shape (BATCH worlds). JAX's
persistent compilation cache (in .jax_cache/) makes reruns faster still.
"""

import contextlib
import importlib
import io
import os
import pathlib
import subprocess
import sys

import jax
import pytest
from absl import flags

from poke_jax.configs import default
from poke_jax.data import dataset
from poke_jax.experiments import cli
from poke_jax.sim import batched
from poke_jax.sim import world as world_lib

BATCH = 16
ROOT = pathlib.Path(__file__).resolve().parents[1]

CACHE_DIR = os.environ.get('JAX_CACHE_DIR', str(ROOT / '.jax_cache'))
jax.config.update('jax_compilation_cache_dir', CACHE_DIR)
jax.config.update('jax_persistent_cache_min_compile_time_secs', 1.0)


def subprocess_env(**variables: str) -> dict[str, str]:
  """This process's environment, with `variables`, for an entry point run as a
  subprocess: its persistent compilation cache is the tests' own (CACHE_DIR), so that it
  reuses the programs that the tests compiled, and theirs."""
  return dict(os.environ, JAX_COMPILATION_CACHE_DIR=CACHE_DIR, **variables)


def tiny_train_config(data_dir, **train):
  """The tiny config training on the dataset at `data_dir`, with `train` fields set."""
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'
    config.train.data_dir = str(data_dir)
    for k, v in train.items():
      config.train[k] = v
  return config


def _reset_flags():
  """Every flag back to unparsed, without the config's override flags (`--config.x`),
  which ml_collections defines while it parses and would define again."""
  for name in [n for n in flags.FLAGS if n.startswith('config.')]:
    delattr(flags.FLAGS, name)
  flags.FLAGS.unparse_flags()


def run_entry_point(name: str, *args: str) -> subprocess.CompletedProcess:
  """`python -m poke_jax.experiments.NAME ARGS` run in this process, its flags parsed
  anew: the exit code and what it printed, as a subprocess's, without the seconds a fresh
  interpreter spends importing JAX and MuJoCo. For the entry points' error paths; the
  tests of what they write (and of a whole stderr) run them as subprocesses."""
  module = importlib.import_module(f'poke_jax.experiments.{name}')
  _reset_flags()
  out, err, hook, argv = io.StringIO(), io.StringIO(), sys.unraisablehook, sys.argv
  sys.argv = [name, *args]   # ml_collections reads the config overrides from sys.argv.
  try:
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
      cli.run(module.main, sys.argv)
    code = 0
  except SystemExit as e:
    code = 0 if e.code is None else e.code
  finally:
    sys.unraisablehook, sys.argv = hook, argv   # cli.run silences the hook after an error.
    _reset_flags()
  return subprocess.CompletedProcess([name, *args], code, out.getvalue(), err.getvalue())


@pytest.fixture(scope='session')
def tiny_config():
  return default.get_config('tiny')


@pytest.fixture(scope='session')
def world(tiny_config):
  return world_lib.PokeWorld(tiny_config.sim, tiny_config.render)


@pytest.fixture(scope='session')
def fns(world):
  """jit(vmap(...)) of the world's pure functions, for batches of BATCH worlds."""
  return batched.jitted(world)


@pytest.fixture
def warp_cpu_kernels():
  """MuJoCo Warp's kernels built for the CPU at clang's -O0 while a test runs. The tests
  check what the kernels compute (against MJX's JAX kernels), not how fast they run; at
  Warp's default -O2 for the CPU their first build takes about 56 s of an 85 s test on
  this 2-core machine, at -O0 about 30 s."""
  import warp  # pylint: disable=g-import-not-at-top
  level, warp.config.optimization_level = warp.config.optimization_level, 0
  yield
  warp.config.optimization_level = level


@pytest.fixture(scope='session')
def tiny_dataset(tmp_path_factory):
  """(config, data_dir, summary) of a tiny dataset generated with the C engine."""
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'
  data_dir = tmp_path_factory.mktemp('data')
  summary = dataset.generate(config, data_dir)
  return config, data_dir, summary


# The two groups of test files that pytest-xdist's two workers run (`--dist loadgroup`,
# pyproject.toml), about equal in time: closed-loop evaluation, the model, rendering, the
# entry points and the notebook (which run after the evaluation fixture has filled the
# persistent compilation cache with the episode programs; the rendering tests find the
# world's programs there, compiled by the other group's first data tests), and the world,
# physics, data and training.
CLOSED_LOOP = ('test_planning.py', 'test_model.py', 'test_imports.py', 'test_render.py',
               'test_entry_points.py', 'test_cli.py', 'test_notebook.py')


def pytest_collection_modifyitems(items):
  """The entry points' runs (show_world, the notebook, train and evaluate) go last: they
  reuse what the other tests compiled through the persistent cache. Each file joins its
  worker's group."""
  last = ('test_cli.py', 'test_notebook.py', 'test_entry_points.py')
  items.sort(key=lambda item: item.fspath.basename in last)
  for item in items:
    group = 'closed_loop' if item.fspath.basename in CLOSED_LOOP else 'world_data_training'
    item.add_marker(pytest.mark.xdist_group(group))
