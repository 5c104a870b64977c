"""Success (final distance under 3 cm), stuck episodes (over 10 cm) and stopping per model
of the 2-D study, from its episodes, with two-level intervals on the failure rates:
  python experiments/results/sim_study_cpu/success.py experiments/results/sim_study_cpu/eval_metrics.json.gz
"""
import sys

import numpy as np

from poke_jax import studies
from poke_jax.evaluation import metrics

suite = metrics.read_results(sys.argv[1])['far']
# The seeds of the study: those of its joint runs at the first size.
seeds = sorted(int(l.rpartition('_s')[2]) for l in suite if l.startswith('greedy@joint_10000_s'))


def final_cm(label):
  return np.asarray(suite[label]['episodes']['distance_curve'], float)[:, -1] * 100


def rows(labels):
  d = np.stack([final_cm(l) for l in labels])
  stopped = np.stack([np.asarray(suite[l]['episodes']['stopped'], bool) for l in labels])
  pokes = np.stack([np.asarray(suite[l]['episodes']['num_pokes'], float) for l in labels])
  return d, stopped, pokes


print('| planner | pairs | success (< 3 cm) | stuck (> 10 cm) | pokes used | stopped | stopped when solved |')
print('| --- | ---: | ---: | ---: | ---: | ---: | ---: |')
failures = {}
for model in ('joint', 'inverse'):
  for size in (10000, 20000, 100000):
    d, s, n = rows([f'greedy@{model}_{size}_s{seed}' for seed in seeds])
    failures[model, size] = (d >= 3).astype(float)
    print(f'| greedy, {model} | {size:,} | {np.mean(d < 3):.0%} | {np.mean(d > 10):.0%} | '
          f'{n.mean():.1f} | {s.mean():.0%} | {s[d < 3].mean():.0%} |')
for name in ('blob', 'oracle', 'random'):
  d, s, n = rows([name])
  failures[name] = (d >= 3).astype(float)
  solved = f'{s[d < 3].mean():.0%}' if (d < 3).any() else '-'
  print(f'| {name} | | {np.mean(d < 3):.0%} | {np.mean(d > 10):.0%} | {n.mean():.1f} | '
        f'{s.mean():.0%} | {solved} |')
print()
print('| failure rate, better against worse | pairs | difference (worse - better) | 95% interval | verdict |')
print('| --- | ---: | ---: | --- | --- |')
for size in (10000, 20000, 100000):
  for better, worse in ((('joint', size), ('inverse', size)), (('joint', size), 'blob')):
    r = studies.compare(failures[better], failures[worse], 'lower')
    name = 'blob' if worse == 'blob' else 'inverse'
    print(f'| joint against {name} | {size:,} | {r["difference"]:+.3f} | '
          f'[{r["ci"][0]:+.3f}, {r["ci"][1]:+.3f}] | {r["verdict"]} |')
