"""Planners against a reference on the same tasks, from an evaluation's metrics.json.

  python experiments/compare_planners.py EVAL/metrics.json [--reference blob] \
      [--metric relative_location_error]

For every suite and every other planner: the ratio of its mean to the reference's, with
a paired bootstrap 95% interval over tasks (`metrics.paired_ratio`), and on how many
tasks it ends below the reference. The `single` suite is compared on pose error.
"""

import argparse
import json
import pathlib

from poke_jax.evaluation import metrics


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('metrics_json')
  parser.add_argument('--reference', default='blob')
  parser.add_argument('--metric', default='relative_location_error')
  args = parser.parse_args()
  path = pathlib.Path(args.metrics_json)
  if not path.is_file():
    raise SystemExit(f'{path}: no such file')
  results = json.loads(path.read_text())
  for suite, by_planner in results.items():
    if args.reference not in by_planner:
      print(f'{suite}: no {args.reference!r} planner to compare with')
      continue
    metric = 'pose_error_deg' if suite == 'single' else args.metric
    reference = by_planner[args.reference]['episodes'][metric]
    for planner, r in by_planner.items():
      if planner == args.reference:
        continue
      c = metrics.paired_ratio(r['episodes'][metric], reference)
      print(f'{suite:<12} {metric:<24} {planner} / {args.reference} = {c["ratio"]:.3f} '
            f'[{c["ratio_ci"][0]:.3f}, {c["ratio_ci"][1]:.3f}], lower on {c["lower"]}/'
            f'{c["tasks"]} tasks')


if __name__ == '__main__':
  main()
