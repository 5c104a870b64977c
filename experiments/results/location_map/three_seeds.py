"""Three training seeds pooled: per task, the mean over seeds of greedy's error, against
blob's on the same task (paired bootstrap over the 32 tasks; experiments/pool_seeds.py).

  python experiments/results/location_map/three_seeds.py   # from the repository root
"""
import subprocess
import sys

R = 'experiments/results/'
runs = {'with the map': [f'location_map/eval_locmap_s{s}.json' for s in range(3)],
        'without': ['poker_cpu/joint_default_near_far_single.json',
                    'poker_cpu/joint_default_s1_near_far_single.json',
                    'location_map/eval_base_s2.json']}
subprocess.run([sys.executable, 'experiments/pool_seeds.py', '--reference',
                R + 'poker_cpu/joint_default_near_far_single.json']
               + [f'{name}=' + ','.join(R + f for f in files) for name, files in runs.items()],
               check=True)
