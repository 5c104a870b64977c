"""Learning curves of training runs: one metric of metrics.jsonl against the step.

  python experiments/plot_curves.py --metric loss --out curves.png RUN_DIR_OR_JSONL...

Draws the training rows and the validation rows (`split: validation`) of each run as two
lines named `RUN train` and `RUN validation`, the run named by its directory.
"""

import argparse
import json
import pathlib

from poke_jax import viz


def curves(paths, metric: str) -> dict:
  series = {}
  for path in map(pathlib.Path, paths):
    jsonl = path / 'metrics.jsonl' if path.is_dir() else path
    if not jsonl.is_file():
      raise SystemExit(f'{path}: no metrics.jsonl')
    name = (path if path.is_dir() else path.parent).name
    rows = [json.loads(l) for l in jsonl.read_text().splitlines() if l.strip()]
    for split in ('train', 'validation'):
      picked = [r for r in rows if r.get('split', 'train') == split and metric in r]
      if picked:
        series[f'{name} {split}'] = ([r['step'] for r in picked], [r[metric] for r in picked])
  if not series:
    raise SystemExit(f'no run has metric {metric!r}')
  return series


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('runs', nargs='+')
  parser.add_argument('--metric', default='loss')
  parser.add_argument('--out', required=True)
  args = parser.parse_args()
  out = viz.write_png(args.out, viz.line_chart(curves(args.runs, args.metric),
                                               f'{args.metric} against step'))
  print(f'wrote {out}')


if __name__ == '__main__':
  main()
