"""What every `python -m poke_jax.experiments.*` entry point shares: flags and errors.

`--config=poke_jax/configs/default.py:VARIANT` picks a config variant and
`--config.sim.num_objects=2` overrides one field (a mistyped field is an error naming it);
`--workdir` is where outputs go. `run(main)` turns the project's own errors (bad input)
into one line on stderr and exit code 1 instead of a traceback.
"""

from __future__ import annotations

import os
import pathlib
import sys
from typing import Callable

from absl import app
from absl import flags
from absl import logging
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


def run(main: Callable[[list[str]], None], argv: list[str] | None = None) -> None:
  """absl's app.run with the project's errors shown as `error: ...` and exit code 1;
  `argv` (the program name first) replaces sys.argv."""
  def guarded(argv):
    logging.set_verbosity(logging.WARNING)  # Library INFO chatter (orbax, TFDS, JAX).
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
