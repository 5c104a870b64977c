"""The two three-seed replications of the `gpu` variant (poker_gpu.md) on the tasks they share.

The H100 runs (`../three_seeds/`) were evaluated on 64 tasks a suite, the H200 runs (this
directory) on 32; the 32 are the first 8 of each pool's 16 (checked here by the tasks'
initial distances). Per suite: each replication against its own blob episodes, the H200
runs against the H100 runs, and the six seeds pooled (per task the mean over the six,
against the mean of the two blob episodes of that task). Paired bootstrap 95% intervals
over the 32 tasks (`metrics.paired_ratio`).

  python experiments/results/poker_gpu/h200_seeds/replications.py
"""

import json
import pathlib

import numpy as np

from poke_jax.evaluation import metrics

HERE = pathlib.Path(__file__).parent
SHARED = np.concatenate([np.arange(16 * p, 16 * p + 8) for p in range(4)])   # Of the 64.


def episodes(run: dict, suite: str, planner: str, metric: str) -> np.ndarray:
  return np.asarray(run[suite][planner]['episodes'][metric], np.float64)


def seeds(run: dict, suite: str, model: str, metric: str) -> np.ndarray:
  """[3, tasks]: the model's three seeds."""
  return np.stack([episodes(run, suite, f'greedy@{model}_s{s}', metric) for s in range(3)])


def ratio(values, reference) -> str:
  r = metrics.paired_ratio(values, reference)
  return f'{r["ratio"]:.3f} [{r["ratio_ci"][0]:.3f}, {r["ratio_ci"][1]:.3f}]'


def main():
  for suite, name in (('near', 'eval_near.json'), ('far', 'eval_far_single.json'),
                      ('single', 'eval_far_single.json')):
    metric = 'pose_error_deg' if suite == 'single' else 'relative_location_error'
    h100 = json.loads((HERE.parent / 'three_seeds' / name).read_text())
    h200 = json.loads((HERE / name).read_text())
    start = lambda run: episodes(run, suite, 'blob', 'distance_curve')[:, 0]
    if not np.allclose(start(h100)[SHARED], start(h200), atol=2e-3):
      raise SystemExit(f'{suite}: the two files do not share the 32 tasks')
    blob100, blob200 = episodes(h100, suite, 'blob', metric)[SHARED], episodes(h200, suite, 'blob', metric)
    blob = (blob100 + blob200) / 2
    print(f'{suite} ({metric}), 32 tasks; blob {blob100.mean():.3f} (H100) and {blob200.mean():.3f} (H200)')
    pooled = {}
    for model in ('joint', 'inverse'):
      a, b = seeds(h100, suite, model, metric)[:, SHARED], seeds(h200, suite, model, metric)
      pooled[model] = np.concatenate([a, b]).mean(0)
      print(f'  {model:7s} H100 seeds {a.mean():.3f}, / their blob {ratio(a.mean(0), blob100)};'
            f' H200 seeds {b.mean():.3f}, / their blob {ratio(b.mean(0), blob200)};'
            f' H200 / H100 seeds {ratio(b.mean(0), a.mean(0))}')
      print(f'  {model:7s} six seeds {pooled[model].mean():.3f}, / blob {ratio(pooled[model], blob)}')
    print(f'  joint / inverse: H100 {ratio(seeds(h100, suite, "joint", metric)[:, SHARED].mean(0), seeds(h100, suite, "inverse", metric)[:, SHARED].mean(0))};'
          f' H200 {ratio(seeds(h200, suite, "joint", metric).mean(0), seeds(h200, suite, "inverse", metric).mean(0))};'
          f' six seeds {ratio(pooled["joint"], pooled["inverse"])}')


if __name__ == '__main__':
  main()
