"""Three training seeds pooled: per task, the mean over seeds of greedy's error, against
blob's on the same task (paired bootstrap over the 32 tasks, `metrics.paired_ratio`).

  python experiments/results/location_map/three_seeds.py   # from the repository root
"""
import json

import numpy as np

from poke_jax.evaluation import metrics

R = 'experiments/results/'
load = lambda f: json.load(open(R + f))
blob = load('poker_cpu/joint_default_near_far_single.json')
runs = {'with the map': [f'location_map/eval_locmap_s{s}.json' for s in range(3)],
        'without': ['poker_cpu/joint_default_near_far_single.json',
                    'poker_cpu/joint_default_s1_near_far_single.json',
                    'location_map/eval_base_s2.json']}
print('three training seeds pooled: per task the mean over seeds of greedy, against blob on '
      'the same 32 tasks')
for name, files in runs.items():
  for suite in ['near', 'far', 'single']:
    k = 'pose_error_deg' if suite == 'single' else 'relative_location_error'
    eps = [load(f)[suite]['greedy']['episodes'] for f in files]
    assert all(e['object'] == blob[suite]['blob']['episodes']['object'] for e in eps)
    g = np.mean([e[k] for e in eps], 0)
    b = np.asarray(blob[suite]['blob']['episodes'][k])
    c = metrics.paired_ratio(g, b)
    seeds = ', '.join(f'{np.mean(e[k]):.3f}' for e in eps)
    print(f"{name:<13} {suite:<7} {k:<24} greedy {g.mean():.3f} (seed means {seeds}), blob "
          f"{b.mean():.3f}; greedy / blob = {c['ratio']:.3f} [{c['ratio_ci'][0]:.3f}, "
          f"{c['ratio_ci'][1]:.3f}]")
