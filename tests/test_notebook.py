"""The Colab-style notebook runs headless on the `tiny` config (so that it cannot rot)."""

import os

import nbclient
import nbformat

from conftest import CACHE_DIR
from conftest import ROOT


def test_notebook_trains_tiny_and_evaluates(tmp_path):
  nb = nbformat.read(ROOT / 'experiments' / 'notebooks' / 'poke_colab.ipynb', as_version=4)
  env = dict(POKE_WORKDIR=str(tmp_path / 'run'), POKE_EPISODES='2',
             JAX_COMPILATION_CACHE_DIR=CACHE_DIR,
             JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS='1')
  old = {k: os.environ.get(k) for k in env}
  os.environ.update(env)  # The kernel inherits this process's environment.
  try:
    nbclient.NotebookClient(nb, timeout=900, kernel_name='python3',
                            resources={'metadata': {'path': str(tmp_path)}}).execute()
  finally:
    for k, v in old.items():
      if v is None:
        os.environ.pop(k, None)
      else:
        os.environ[k] = v
  outputs = [o for cell in nb.cells if cell.cell_type == 'code' for o in cell.get('outputs', [])]
  assert any('image/png' in o.get('data', {}) for o in outputs)
  text = ''.join(o.get('text', '') for o in outputs)
  assert 'relative_location_error' in text and 'greedy' in text and 'oracle' in text
  assert (tmp_path / 'run' / 'checkpoints').is_dir()
