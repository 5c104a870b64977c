#!/usr/bin/env bash
# Two parts of experiments/device_bench.sh at once on one GPU machine, so that one holds
# the host's cores while the other holds the GPU:
#   bash experiments/device_together.sh start [PART_A PART_B]   (default: poker pipeline)
#   bash experiments/device_together.sh collect [SECONDS]       (default 540)
# `start` runs both at once, each in a process session of its own so that both outlast
# the call that starts them. PART_B (the pipeline part, which reads $WAIT_FOR) starts its
# warm-up at once and its pipeline once PART_A's dataset is made (/tmp/gpu$PAIRS.done,
# PAIRS default 100000) or PART_A has ended. GPU memory is taken as needed
# (XLA_PYTHON_CLIENT_PREALLOCATE=false), each process within its cap. Each part's $OUT is
# /tmp/together/PART. `collect`, in the same call or a later one to the same machine,
# waits up to SECONDS while either part runs, then packs each part's files
# into $OUT/PART.tgz.
set -uo pipefail
res=/tmp/together
case ${1:?start or collect} in
  start)
    a=${2:-poker}; b=${3:-pipeline}
    mkdir -p $res/$a $res/$b
    export XLA_PYTHON_CLIENT_PREALLOCATE=false
    OUT=$res/$a setsid bash experiments/device_bench.sh $a > $res/$a/bench.log 2>&1 < /dev/null &
    echo $! > $res/$a.pid
    # The pipeline part's warm-up starts at once, its pipeline after $a's dataset.
    OUT=$res/$b WAIT_FOR=/tmp/gpu${PAIRS:-100000}.done WAIT_PID=$(cat $res/$a.pid) \
      setsid bash experiments/device_bench.sh $b > $res/$b/bench.log 2>&1 < /dev/null &
    echo $! > $res/$b.pid
    echo "started $a (pid $(cat $res/$a.pid)) and $b (pid $(cat $res/$b.pid)) at $(date +%T)";;
  collect)
    for i in $(seq ${2:-540}); do
      alive=
      for f in $res/*.pid; do kill -0 $(cat $f) 2> /dev/null && alive=1; done
      [ -n "$alive" ] || break
      sleep 1
    done
    for d in $res/*/; do
      part=$(basename $d)
      tar czf "${OUT:-/tmp}/$part.tgz" -C $res $part
      echo "== $part: $(kill -0 $(cat $res/$part.pid) 2> /dev/null && echo running || echo ended)"
      tail -5 $d/bench.log
    done;;
esac
