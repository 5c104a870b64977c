"""Whether two poke datasets hold the same records: every split, shard by shard, record by
record, decoded field by field (a record's bytes differ from process to process: the
serialized feature map's order follows the process's string hashing).

  python experiments/results/shard_writers/same_records.py DATA_DIR_A DATA_DIR_B
"""

import pathlib
import sys

import numpy as np
import tensorflow_datasets as tfds
from array_record.python import array_record_data_source

VERSION = 'poke_dataset/1.4.0'


def main(a: str, b: str) -> None:
  da, db = pathlib.Path(a) / VERSION, pathlib.Path(b) / VERSION
  features = tfds.builder_from_directory(str(da)).info.features
  shards_a = sorted(p.name for p in da.glob('*.array_record-*'))
  assert shards_a == sorted(p.name for p in db.glob('*.array_record-*')), 'other shards'
  records = 0
  for name in shards_a:
    ra = array_record_data_source.ArrayRecordDataSource([str(da / name)])
    rb = array_record_data_source.ArrayRecordDataSource([str(db / name)])
    assert len(ra) == len(rb), name
    for i in range(len(ra)):
      x, y = features.deserialize_example_np(ra[i]), features.deserialize_example_np(rb[i])
      assert x.keys() == y.keys()
      for key in x:
        assert np.array_equal(x[key], y[key]), (name, i, key)
    records += len(ra)
  print(f'{len(shards_a)} shards, {records} records: the same in {a} and {b}')


if __name__ == '__main__':
  main(*sys.argv[1:3])
