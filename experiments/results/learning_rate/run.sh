#!/usr/bin/env bash
# The main job's learning rate (and conv-k keypoint features) on its dataset and its 800
# steps of 64, on 2 CPU cores (about 5 minutes a run), then the 2e-3 run in closed loop on
# the 32 tasks of poker_cpu.md (about 17 minutes):
#   bash experiments/results/learning_rate/run.sh OUT
# The 1e-3 runs are those of split_trunk/run.sh (arena_splitTrue_s0 and _s1, the same
# config); each run's validation (the whole split) is one JSON line in OUT/results.jsonl.
set -euo pipefail
out=${1:?usage: run.sh OUT}; mkdir -p "$out"
[ -d "$out/arena/data" ] || python -m poke_jax.experiments.generate --workdir "$out/arena" \
    --config.data.no_poke_distance=0.015 | tail -1
sweep() { python experiments/sweep.py --data_dir "$out/arena/data" --out "$out" "$@" \
  | grep '^{' | tee -a "$out/results.jsonl"; }
# The runs measure the model without the location map (model.location_map off).
off=model.location_map=False
sweep --seeds 0 kp2:model.keypoints=2,$off kp3:model.keypoints=3,$off lr2e3:train.learning_rate=0.002,$off
sweep --seeds 1 lr2e3:train.learning_rate=0.002,$off
sweep --seeds 0 lr4e3:train.learning_rate=0.004,$off
# The 2e-3 run of seed 0 in closed loop beside blob. It is the main job at 2e-3: `python -m
# poke_jax.experiments.train --config.train.learning_rate=0.002
# --config.model.location_map=False` from a clean workdir keeps
# the same parameters (the same best.json digest, path-sha256:3b2f3138...; its log, with
# the wall time, is main_job_lr2e3.txt).
python -m poke_jax.experiments.evaluate --workdir "$out/lr2e3_s0" --out "$out/eval_lr2e3" \
  --config.eval.suites=near,far,single --config.eval.planners=greedy,blob \
  --config.eval.num_episodes=32
python experiments/compare_planners.py "$out/eval_lr2e3/metrics.json"
# Greedy at 2e-3 against greedy of the main job at 1e-3, task by task (poker_cpu.md).
python experiments/compare_planners.py "$out/eval_lr2e3/metrics.json" \
  --against experiments/results/poker_cpu/joint_default_near_far_single.json | grep greedy
