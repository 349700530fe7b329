#!/usr/bin/env bash
# Single-view time-contrastive TCN + end-effector regression: the seed's setup, with a validation split.
#
#   bash recipes/train_tcn.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# Anchor at t; positives t+-1..pos_window and negatives t+-neg_window from the same camera (7 frames per camera
# per sample); loss = 0.4 * triplet + regression. The last EVAL_SPLIT of each arm's episodes is held out
# (needs >= 2 episodes per arm), its loss is logged every EVAL_STEPS, a checkpoint is saved as often, and
# `rtcn best-checkpoint` then picks the one with the lowest held-out end-effector error (early stopping).
# Equivalent stock command (what `rtcn train` runs; see rtcn.policies.tcn.train.train_command):
#   lerobot-train --policy.discover_packages_path=rtcn --policy.type=tcn --policy.tcn_loss=triplet \
#     --dataset.repo_id=REPO_ID --dataset.root=DATASET_ROOT --policy.device=cpu --policy.push_to_hub=false \
#     --steps=3000 --batch_size=8 --output_dir=OUTPUT_DIR --dataset.eval_split=0.1 --eval_steps=250 ...
set -euo pipefail
ROOT=${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]}
OUT=${2:-outputs/train/tcn}
shift $(( $# < 2 ? $# : 2 ))
RTCN=${RTCN:-.venv/bin/rtcn}
LOSS=${LOSS:-triplet}
STEPS=${STEPS:-3000}          # 0.3-0.8 s per step on 2 CPU cores at 64 px, batch 8: 15-40 min
BATCH=${BATCH:-8}
EVAL_SPLIT=${EVAL_SPLIT:-0.1}
EVAL_STEPS=${EVAL_STEPS:-250}

"$RTCN" train --root "$ROOT" --output-dir "$OUT" --loss "$LOSS" --steps "$STEPS" --batch-size "$BATCH" -- \
  "--dataset.eval_split=$EVAL_SPLIT" "--eval_steps=$EVAL_STEPS" "--save_freq=$EVAL_STEPS" "--log_freq=50" \
  "--num_workers=1" "$@"
"$RTCN" best-checkpoint --run-dir "$OUT"
