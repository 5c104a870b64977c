"""Lets TFDS write datasets larger than its 1 GB in-memory shuffle buffer without TensorFlow.

TFDS 4.9's example shuffler (`tensorflow_datasets.core.shuffle`) spills to temporary
bucket files through `tf.io.gfile` once a split exceeds 1 GB, and so imports TensorFlow.
Everything else of building and reading array_record datasets runs without it. Here the
shuffler's `tf` is given local-file equivalents of the four calls it makes (GFile,
exists, remove, ResourceExhaustedError), leaving TFDS otherwise untouched. Datasets are
written to local paths, which is all this project does.
"""

from __future__ import annotations

import os
import resource
import types

from tensorflow_datasets.core import shuffle


class _ResourceExhaustedError(OSError):
  message = ''


def _gfile(path, mode='rb'):
  return open(os.fspath(path), mode)  # pylint: disable=unspecified-encoding


_LOCAL_TF = types.SimpleNamespace(
    io=types.SimpleNamespace(gfile=types.SimpleNamespace(
        GFile=_gfile, exists=lambda p: os.path.exists(os.fspath(p)),
        remove=lambda p: os.remove(os.fspath(p)))),
    errors=types.SimpleNamespace(ResourceExhaustedError=_ResourceExhaustedError))


def install() -> None:
  """Points the shuffler at local files unless TensorFlow itself is installed."""
  try:
    import tensorflow  # pylint: disable=g-import-not-at-top,unused-import
  except ImportError:
    shuffle.tf = _LOCAL_TF
    # The spill keeps one file per bucket open (shuffle.BUCKETS_NUMBER, 1,000).
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = shuffle.BUCKETS_NUMBER + 256
    if soft < want and (hard == resource.RLIM_INFINITY or hard >= want):
      resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
