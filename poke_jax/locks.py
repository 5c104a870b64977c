"""Advisory workdir locks, so that two processes never write one run, dataset or evaluation.

  with locks.hold(workdir, 'train'):
    ...   # A second process asking for the same workdir gets WorkdirBusy at once.

A lock is `fcntl.flock` on WORKDIR/.lock, which the kernel releases when the process that
holds it ends, however it ends: a lock file left behind by a dead process names its last
holder but holds nothing, and the next process simply takes it over (no stale-lock
guessing from pids). The file records the holder's pid, host, command and start time, which
a refused process prints. Within one process a held lock may be taken again (the train job
generating its dataset holds its workdir's and the dataset's). `flock` is reliable on local
filesystems; on network filesystems that do not support it, runs of several hosts should
let one process (the trainer's process 0) hold the lock, as the trainer does.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import json
import os
import pathlib
import socket
import sys

LOCK_FILE = '.lock'
_HELD: dict[str, tuple[int, int]] = {}   # Resolved path -> (file descriptor, depth).


class WorkdirBusy(FileExistsError):
  """Another live process holds the workdir's lock."""


def holder(path: str | pathlib.Path) -> dict:
  """What the lock file of workdir `path` says of its last holder ({} if nothing)."""
  try:
    return json.loads((pathlib.Path(path) / LOCK_FILE).read_text() or '{}')
  except (OSError, ValueError):
    return {}


@contextlib.contextmanager
def hold(path: str | pathlib.Path, what: str):
  """Holds the lock of workdir `path` (created if missing) for `what` (e.g. 'train');
  raises WorkdirBusy naming the holder if another live process has it."""
  path = pathlib.Path(path)
  path.mkdir(parents=True, exist_ok=True)
  key = str(path.resolve())
  if key in _HELD:
    fd, depth = _HELD[key]
    _HELD[key] = (fd, depth + 1)
    try:
      yield
    finally:
      fd, depth = _HELD[key]
      _HELD[key] = (fd, depth - 1)
    return
  fd = os.open(path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
  try:
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
  except BlockingIOError:
    os.close(fd)
    h = holder(path)
    who = (f'{h.get("what", "a process")} (pid {h.get("pid", "?")} on {h.get("host", "?")}, '
           f'since {h.get("since", "?")})') if h else 'another process'
    raise WorkdirBusy(f'{path} is in use by {who}: wait for it to finish or use another '
                      f'workdir') from None
  record = dict(what=what, pid=os.getpid(), host=socket.gethostname(),
                since=datetime.datetime.now().isoformat(timespec='seconds'),
                command=' '.join(sys.argv))
  os.ftruncate(fd, 0)
  os.pwrite(fd, json.dumps(record).encode(), 0)
  _HELD[key] = (fd, 1)
  try:
    yield
  finally:
    fd, depth = _HELD.pop(key)
    os.ftruncate(fd, 0)    # The file stays (removing it would race a new holder).
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)
