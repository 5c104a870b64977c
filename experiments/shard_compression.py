"""Write and read speed, and size, of a dataset's records under each `data.compression`.

  python experiments/shard_compression.py --data_dir WORKDIR/data [--records 8000] \
      [--repeat 3] [--compressions zstd:3,zstd:1,snappy] [--out DIR]

Takes the first --records serialized pairs of the dataset's train split (repeated
--repeat times), writes them to one array_record shard with each --compressions
(`data.compression` values, as `generate`'s final shard writes do, on one thread), then
reads the shard back in the training input's batches of 4,096; one line per option with
MB/s of serialized pairs and the shard's size. The shards go to --out (default a
temporary directory, removed after). Image content decides how well the records compress,
so the figures are those of the dataset given.
"""

import argparse
import os
import pathlib
import sys
import tempfile
import time

from array_record.python import array_record_data_source

from poke_jax.data import dataset


def measure(records: list, directory: pathlib.Path, compressions) -> list[dict]:
  total = sum(map(len, records))
  rows = []
  for name in compressions:
    path = directory / f'{name.replace(":", "")}.array_record'
    writer = dataset.CompressedExampleWriter(name)
    tic = time.perf_counter()
    writer.write(path, ((None, r) for r in records))
    write_s = time.perf_counter() - tic
    source = array_record_data_source.ArrayRecordDataSource([os.fspath(path)])
    tic = time.perf_counter()
    for start in range(0, len(source), 4096):
      source.__getitems__(list(range(start, min(start + 4096, len(source)))))
    read_s = time.perf_counter() - tic
    rows.append(dict(compression=name, options=writer.options, write_mb_s=total / write_s / 1e6,
                     read_mb_s=total / read_s / 1e6, size_mb=path.stat().st_size / 1e6,
                     raw_mb=total / 1e6))
  return rows


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('--data_dir', required=True, help='A generated dataset (WORKDIR/data).')
  parser.add_argument('--records', type=int, default=8000)
  parser.add_argument('--repeat', type=int, default=3)
  parser.add_argument('--out', default='', help='Where the shards go (default: removed).')
  parser.add_argument('--compressions', default='zstd:3,zstd:2,zstd:1,snappy,uncompressed')
  args = parser.parse_args()
  compressions = args.compressions.split(',')
  try:
    for name in compressions:
      dataset.shard_options(name)
  except ValueError as e:
    print(f'error: {e}', file=sys.stderr)
    return 2
  if args.records <= 0 or args.repeat <= 0:
    print('error: --records and --repeat must be positive', file=sys.stderr)
    return 2
  version_dir = pathlib.Path(args.data_dir) / dataset.NAME / str(dataset.PokeDataset.VERSION)
  shards = sorted(version_dir.glob(f'{dataset.NAME}-train.array_record-*'))
  if not shards:
    print(f'error: no train split of a poke dataset in {version_dir}', file=sys.stderr)
    return 2
  source = array_record_data_source.ArrayRecordDataSource([os.fspath(s) for s in shards])
  records = source.__getitems__(list(range(min(args.records, len(source))))) * args.repeat
  print(f'{len(records)} records ({sum(map(len, records)) / len(records) / 1e3:.1f} KB each) '
        f'of {version_dir}')
  with tempfile.TemporaryDirectory() as tmp:
    out = pathlib.Path(args.out or tmp)
    out.mkdir(parents=True, exist_ok=True)
    for row in measure(records, out, compressions):
      print(f'{row["compression"]:12s} ({row["options"]}): write {row["write_mb_s"]:.0f} MB/s, '
            f'read {row["read_mb_s"]:.0f} MB/s, {row["size_mb"]:.0f} MB of '
            f'{row["raw_mb"]:.0f} MB', flush=True)
  return 0


if __name__ == '__main__':
  sys.exit(main())
