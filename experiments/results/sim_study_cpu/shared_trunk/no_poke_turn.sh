#!/usr/bin/env bash
# The plane world's no-poke pairs turned by up to data.no_poke_turn: 0.5 rad (the default)
# against 0.1, each a 20,000-pair sim2d_cpu dataset and one inverse-only run of the
# variant's 1,500 steps with one shared trunk (model.split_trunk=False); prints each
# run's validation JSON line (sweep.py).
#   bash experiments/results/sim_study_cpu/shared_trunk/no_poke_turn.sh OUT
set -euo pipefail
out=${1:?usage: no_poke_turn.sh OUT}
for turn in 0.5 0.1; do
  python -m poke_jax.experiments.generate --workdir "$out/turn$turn" \
    --config=poke_jax/configs/default.py:sim2d_cpu --config.data.num_pokes=20000 \
    --config.data.no_poke_turn=$turn 2>&1 | tail -1
  python experiments/sweep.py --variant sim2d_cpu --data_dir "$out/turn$turn/data" \
    --out "$out/runs" "inverse_turn$turn:model.fwd_weight=0.0,data.num_pokes=20000,data.no_poke_turn=$turn,model.split_trunk=False" \
    2>&1 | grep '^{'
done
