"""Loading a trained model from a training workdir, with errors that say what is missing."""

from __future__ import annotations

import json
import pathlib

import jax
import ml_collections
import orbax.checkpoint as ocp

from poke_jax import checkpointing
from poke_jax.models import networks


def load_config(workdir: str | pathlib.Path) -> ml_collections.ConfigDict:
  """The resolved config a training run wrote to WORKDIR/config.json."""
  workdir = pathlib.Path(workdir)
  if not workdir.is_dir():
    raise FileNotFoundError(f'workdir {workdir} does not exist')
  path = workdir / 'config.json'
  if not path.is_file():
    raise FileNotFoundError(f'workdir {workdir} has no config.json: it holds no training '
                            f'run (train with python -m poke_jax.experiments.train)')
  return ml_collections.ConfigDict(json.loads(path.read_text()))


def _best_record(workdir: str | pathlib.Path) -> dict:
  """WORKDIR/best.json ({step, metric, value, digest}), {} if there is none."""
  path = pathlib.Path(workdir) / 'best.json'
  if not path.is_file():
    return {}
  try:
    record = json.loads(path.read_text())
    int(record['step'])
    return record
  except (ValueError, KeyError, TypeError):
    raise ValueError(f'{path} is not a best-checkpoint record (step, metric, value)') from None


def best_step(workdir: str | pathlib.Path) -> int | None:
  """The step of the parameters training kept as its best (WORKDIR/best.json), or None."""
  record = _best_record(workdir)
  return int(record['step']) if record else None


def load_params(config: ml_collections.ConfigDict, workdir: str | pathlib.Path,
                step: int | None = None, which: str | None = None):
  """Model parameters of a training run, and their step.

  `which` (default `config.eval.checkpoint`, else 'best'): 'best' loads the parameters
  training kept for their validation (WORKDIR/best, see `trainer.BestParams`), or the
  latest checkpoint where the run kept none; 'latest' the latest (or `step`) checkpoint
  in WORKDIR/checkpoints. Raises FileNotFoundError if there is none and ValueError if it
  does not fit the model of `config`, each naming the workdir.
  """
  workdir = pathlib.Path(workdir)
  if which is None:
    which = config.get('eval', {}).get('checkpoint', 'best')
  if which not in ('best', 'latest'):
    raise ValueError(f"eval.checkpoint={which!r}: choose 'best' or 'latest'")
  kept = best_step(workdir) if step is None and which == 'best' else None
  params_only = kept is not None
  if params_only:
    directory, step = (workdir / 'best').absolute(), kept
  else:
    directory = (workdir / 'checkpoints').absolute()
  if not directory.is_dir():
    raise FileNotFoundError(f'workdir {workdir} has no {directory.name}/ directory')
  with ocp.CheckpointManager(directory) as manager:
    step = manager.latest_step() if step is None else step
    if step is None or step not in manager.all_steps():
      raise FileNotFoundError(f'workdir {workdir} has no checkpoint'
                              + ('' if step is None else f' at step {step}')
                              + (' in best/' if params_only else ''))
    target = networks.abstract_params(networks.make_model(config))
    if params_only:
      expected, part = _best_record(workdir).get('digest'), ''
    else:
      # A training checkpoint holds the optimizer's state too, restored in the layout
      # stored with it: loading needs no knowledge of the trainer's state.
      expected, part = checkpointing.Digests(workdir).get(step), 'params'
    params = checkpointing.restore(manager, step, target, workdir, 'its config.json',
                                   expected_digest=expected, part=part)
  # Host arrays: restored ones are committed to a device with a sharding, which jitted
  # programs taking them would carry into their HLO, so that a planner program compiled
  # for freshly initialized parameters would not be found in the persistent
  # compilation cache for loaded ones (nor the other way round).
  params = jax.device_get(params)
  if not checkpointing.all_finite(params):
    raise ValueError(f'the parameters of step {step} in {workdir} are not finite: the run '
                     f'diverged; train it again (e.g. with a lower train.learning_rate)')
  return params, int(step)
