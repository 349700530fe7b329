#!/usr/bin/env bash
# Single-view time-contrastive TCN (the seed's loss) + end-effector regression, with validation and early stopping.
#
#   bash recipes/train_tcn.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# Anchor at t; positives t+-1..pos_window and negatives t+-neg_window from the same camera (7 frames per camera
# per sample, hence 8 samples per step: about the images per step of the other recipes at batch 32);
# loss = 0.4 * triplet + regression. Everything else is the package default, the learning study's set-up
# (docs/learning.md). `rtcn train` holds out the last 10% of each arm's episodes, evaluates and saves a
# checkpoint every 375 steps, and `rtcn best-checkpoint` then picks the one with the lowest held-out
# end-effector error (early stopping). The stock command it runs is printed at the top of OUTPUT_DIR/train.log
# (rtcn.runs.train.train_command).
set -euo pipefail
ROOT=${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]}
OUT=${2:-outputs/train/tcn}
shift $(( $# < 2 ? $# : 2 ))
RTCN=${RTCN:-.venv/bin/rtcn}
LOSS=${LOSS:-triplet}
BATCH=${BATCH:-8}
STEPS=${STEPS:-3000}

"$RTCN" train --root "$ROOT" --out "$OUT" --loss "$LOSS" --steps "$STEPS" --batch-size "$BATCH" -- "$@"
"$RTCN" best-checkpoint --run-dir "$OUT"
