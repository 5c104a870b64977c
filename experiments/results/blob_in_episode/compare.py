"""Blob's figures on the same tasks from two evaluations' metrics.json, task by task.

  python experiments/results/blob_in_episode/compare.py BEFORE.json AFTER.json

Prints, per suite, blob's mean [bootstrap 95% interval] and median relative location
error and pose error in each file, the tasks whose target objects differ (there should be
none: the same tasks), and how many tasks agree within 1e-3 and the largest difference.
"""
import json
import sys

import numpy as np

before, after = (json.load(open(p)) for p in sys.argv[1:3])
for suite in before:
  if suite not in after:
    continue
  a, b = before[suite]['blob'], after[suite]['blob']
  assert a['episodes']['object'] == b['episodes']['object'], f'{suite}: other tasks'
  for m in ('relative_location_error', 'pose_error_deg'):
    x, y = (np.asarray(r['episodes'][m]) for r in (a, b))
    d = np.abs(x - y)
    print(f'{suite:<7} {m:<24} before {a[m]["mean"]:.3f} [{a[m]["mean_ci"][0]:.3f}, '
          f'{a[m]["mean_ci"][1]:.3f}] median {a[m]["median"]:.3f} | after {b[m]["mean"]:.3f} '
          f'[{b[m]["mean_ci"][0]:.3f}, {b[m]["mean_ci"][1]:.3f}] median {b[m]["median"]:.3f} | '
          f'{int(np.sum(d < 1e-3))}/{len(d)} tasks within 1e-3, largest difference {d.max():.3f}')
  print(f'{suite:<7} success before {a["success_rate"]["mean"]:.3f} after '
        f'{b["success_rate"]["mean"]:.3f}; pokes before {a["num_pokes"]["mean"]:.2f} after '
        f'{b["num_pokes"]["mean"]:.2f}')
