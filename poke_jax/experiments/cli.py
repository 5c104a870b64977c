"""What every `python -m poke_jax.experiments.*` entry point shares: flags and errors.

`--config=poke_jax/configs/default.py:VARIANT` picks a config variant and
`--config.sim.num_objects=2` overrides one field (a mistyped field is an error naming it);
`--workdir` is where outputs go. `run(main)` turns the project's own errors (bad input)
into one line on stderr and exit code 1 instead of a traceback, and keeps XLA's compiled
programs between runs in JAX's persistent compilation cache (`compilation_cache_dir`), so
that a second run of an entry point (another seed, an evaluation after training) skips
most of its compilation.
"""

from __future__ import annotations

import os
import pathlib
import sys
from typing import Callable

from absl import app
from absl import flags
from absl import logging
import jax
from ml_collections import config_flags

DEFAULT_CONFIG = str(pathlib.Path(__file__).resolve().parents[1] / 'configs' / 'default.py')

# Errors that mean "the input (or the run it leads to) is wrong", reported in one line.
USER_ERRORS = (ValueError, OSError, KeyError, FloatingPointError)


class UserError(Exception):
  """Bad input found by an entry point; its message is shown as is."""


def define_flags(default_workdir: str | None = None, variant: str = 'default') -> None:
  """Defines --config (default: `variant` of configs/default.py) and --workdir, once per
  process: a process that imports several entry points (the tests run their error paths
  in one) shares them, with the first definition's defaults."""
  if 'config' in flags.FLAGS:
    return
  default = DEFAULT_CONFIG if variant == 'default' else f'{DEFAULT_CONFIG}:{variant}'
  config_flags.DEFINE_config_file('config', default, 'Config file and variant.',
                                  lock_config=True)
  flags.DEFINE_string('workdir', default_workdir, 'Directory for outputs.')


def workdir(path: str | None) -> pathlib.Path:
  """Creates `path` if needed and checks that it can be written, with a one-line error."""
  if not path:
    raise UserError('--workdir is required')
  p = pathlib.Path(path).expanduser()
  if p.exists() and not p.is_dir():
    raise UserError(f'workdir {p} exists and is not a directory')
  try:
    p.mkdir(parents=True, exist_ok=True)
  except OSError as e:
    raise UserError(f'cannot create workdir {p}: {e.strerror}') from e
  if not os.access(p, os.W_OK | os.X_OK):
    raise UserError(f'workdir {p} is not writable')
  return p


def compilation_cache_dir() -> str | None:
  """The entry points' own folder for compiled programs, made if needed:
  ~/.cache/poke_jax/jax (under $XDG_CACHE_HOME where that is set); None where it cannot
  be made or written."""
  home = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
  path = os.path.join(home, 'poke_jax', 'jax')
  try:
    os.makedirs(path, exist_ok=True)
  except OSError:
    return None
  return path if os.access(path, os.W_OK | os.X_OK) else None


def use_compilation_cache() -> None:
  """Turns on JAX's persistent compilation cache: in $JAX_COMPILATION_CACHE_DIR where it
  is set (JAX reads it itself; empty turns the cache off), else in a folder a caller (a
  test) configured, else in `compilation_cache_dir`. It caches every program, not only
  those that compile for over a second (JAX's default; unless
  $JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS says otherwise): a 3,000-pair generate
  compiles about 90 small programs, and a warm cache of them saves it 14 s of 36 on 2
  CPU cores (experiments/results/compilation_cache_cpu.md)."""
  if 'JAX_COMPILATION_CACHE_DIR' in os.environ:
    if not os.environ['JAX_COMPILATION_CACHE_DIR']:
      return
  elif jax.config.jax_compilation_cache_dir:
    return   # A caller's folder, with the caller's settings.
  else:
    path = compilation_cache_dir()
    if not path:
      return
    jax.config.update('jax_compilation_cache_dir', path)
  if 'JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS' not in os.environ:
    jax.config.update('jax_persistent_cache_min_compile_time_secs', 0.0)


def _parse_flags(argv: list[str]) -> list[str]:
  """absl's flag parsing, with a bad flag or config override (a mistyped field, a value
  of the wrong type) answered by one line on stderr and exit code 1."""
  try:
    return flags.FLAGS(argv)
  except (flags.Error, AttributeError, KeyError, TypeError, ValueError) as e:
    message = str(e.args[0] if e.args else e).replace('\\n', ' ').replace("\\'", "'")
    message = ' '.join(message.split())
    if isinstance(e, AttributeError):   # ml_collections' answer to a mistyped field.
      message = 'no config field ' + message.replace("'", '')
    print(f'error: {message}', file=sys.stderr)
    sys.exit(1)


def run(main: Callable[[list[str]], None], argv: list[str] | None = None,
        compilation_cache: bool = True) -> None:
  """absl's app.run with the project's errors shown as `error: ...` and exit code 1;
  `argv` (the program name first) replaces sys.argv. `compilation_cache` False leaves
  the persistent compilation cache as JAX configures it (the benchmark, whose first
  calls time the compilation)."""
  def guarded(argv):
    logging.set_verbosity(logging.WARNING)  # Library INFO chatter (orbax, TFDS, JAX).
    if compilation_cache:
      use_compilation_cache()
    try:
      main(argv)
    except (UserError, *USER_ERRORS) as e:
      message = e.args[0] if isinstance(e, KeyError) and e.args else e
      print(f'error: {message}', file=sys.stderr)
      # A failed orbax restore leaves reads pending, whose coroutines are collected at
      # exit with "Exception ignored" tracebacks: the one line above says what failed.
      sys.unraisablehook = lambda unraisable: None
      sys.exit(1)
  app.run(guarded, argv=argv, flags_parser=_parse_flags)
