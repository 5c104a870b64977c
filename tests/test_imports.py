"""The package's layers: no import cycles, and planning and evaluation free of training."""

import ast
import pathlib
import subprocess
import sys

import jax
import numpy as np
import orbax.checkpoint as ocp

from conftest import ROOT
from poke_jax import checkpointing
from poke_jax.configs import default
from poke_jax.training import trainer

PACKAGE = ROOT / 'poke_jax'


def _module(path: pathlib.Path) -> str:
  parts = path.relative_to(ROOT).with_suffix('').parts
  return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _graph() -> dict[str, set[str]]:
  """{module: the poke_jax modules it imports}, from the source (imports inside functions
  included), for every module of the package."""
  modules = {_module(p): p for p in PACKAGE.rglob('*.py')}
  graph = {}
  for name, path in modules.items():
    edges = set()
    for node in ast.walk(ast.parse(path.read_text())):
      if isinstance(node, ast.Import):
        targets = [a.name for a in node.names]
      elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
        targets = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
      else:
        continue
      edges |= {t for t in targets if t in modules and t != name and t != 'poke_jax'}
    graph[name] = edges
  return graph


def _cycle(graph) -> list[str]:
  """One import cycle as a list of modules, [] if there is none."""
  state, stack = {}, []

  def visit(node):
    state[node] = 'open'
    stack.append(node)
    for nxt in sorted(graph[node]):
      if state.get(nxt) == 'open':
        return stack[stack.index(nxt):] + [nxt]
      if nxt not in state and (found := visit(nxt)):
        return found
    state[node] = 'done'
    stack.pop()
    return []

  for node in sorted(graph):
    if node not in state and (found := visit(node)):
      return found
  return []


def test_the_package_has_no_import_cycles():
  graph = _graph()
  assert len(graph) > 30 and 'poke_jax.planning.episodes' in graph
  assert _cycle(graph) == [], ' -> '.join(_cycle(graph))


def test_cycles_are_found():
  """The check itself: a graph with a cycle is caught."""
  assert _cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
  assert _cycle({'a': {'b'}, 'b': set()}) == []


def test_planning_and_evaluation_import_nothing_from_training(tmp_path):
  """In a fresh interpreter: the planners, the closed loop and loading a trained model's
  parameters from a training checkpoint (optimizer state and all) import no optimizer, no
  trainer and no input pipeline; nor does their source, even inside functions."""
  config = default.get_config('tiny')
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  with ocp.CheckpointManager((tmp_path / 'checkpoints').absolute()) as manager:
    manager.save(3, args=ocp.args.StandardSave(state))
  checkpointing.Digests(tmp_path).record(3, checkpointing.digest(state), [3])
  (tmp_path / 'config.json').write_text(config.to_json())
  code = ('import sys; import numpy as np; import poke_jax.planning.episodes, '
          'poke_jax.planning.blob, poke_jax.evaluation.runner, poke_jax.evaluation.figures; '
          'from poke_jax.evaluation import checkpoints; '
          f'params, step = checkpoints.load_params(checkpoints.load_config({str(tmp_path)!r}), '
          f"{str(tmp_path)!r}, which='latest'); "
          "print(step, float(np.sum(params['encoder']['conv1']['kernel']))); "
          "print(sorted(m for m in sys.modules if m.startswith('poke_jax.training')))")
  out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
  assert out.returncode == 0, out.stderr[-2000:]
  loaded, imported = out.stdout.strip().splitlines()[-2:]
  kernel = float(np.sum(np.asarray(state.params['encoder']['conv1']['kernel'])))
  assert loaded.split()[0] == '3' and abs(float(loaded.split()[1]) - kernel) < 1e-4
  assert imported == '[]'
  graph = _graph()
  lower = ('poke_jax.planning', 'poke_jax.evaluation', 'poke_jax.models', 'poke_jax.sim')
  in_package = lambda module, package: module == package or module.startswith(package + '.')
  for name, edges in graph.items():
    if any(in_package(name, package) for package in lower):
      assert not {e for e in edges if in_package(e, 'poke_jax.training')}, name
