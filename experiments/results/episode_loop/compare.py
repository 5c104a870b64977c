"""Sets two `trajectories.py` outputs side by side: per suite and planner, whether the
executed pokes, images and final poses agree, and the first poke at which they differ.

  python experiments/results/episode_loop/compare.py BEFORE.npz AFTER.npz
"""

import sys

import numpy as np

a, b = np.load(sys.argv[1]), np.load(sys.argv[2])
for key in sorted({k.rsplit('/', 1)[0] for k in a.files}):
  ex = a[f'{key}/executed']
  pokes = np.abs(a[f'{key}/actions'] - b[f'{key}/actions']).max(-1) > 1e-5
  first = [int(np.argmax(p)) if p.any() else None for p in pokes]
  image = np.abs(a[f'{key}/images'].astype(int) - b[f'{key}/images'].astype(int)).max()
  pos = np.abs(a[f'{key}/final_pos'] - b[f'{key}/final_pos']).max()
  same = (np.array_equal(ex, b[f'{key}/executed']) and not (pokes & ex).any()
          and image == 0 and pos < 1e-5)
  print(f'{key:<14} {"identical" if same else "differs":<10} first differing poke per '
        f'episode {first}, largest image difference {image}, final position {pos:.4f} m, '
        f'pokes executed {ex.sum(1).tolist()} / {b[f"{key}/executed"].sum(1).tolist()}')
