#!/usr/bin/env bash
# Multi-view TCN (n-pairs) + end-effector regression.
#
#   bash recipes/train_mvtcn.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# Positive = the same instant seen by the other camera, negatives = the other moments of the batch, so only
# frame t is loaded per sample (batch 32). Needs two or more cameras. Colour channels are shuffled per image:
# colours are randomized per frame but shared by the cameras of one instant, and without the shuffle the
# loss matches views by colour instead of by pose (docs/learning.md). Same validation and early stopping as
# train_tcn.sh.
set -euo pipefail
LOSS=npairs BATCH=${BATCH:-32} exec bash "$(dirname "$0")/train_tcn.sh" "${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR]}" \
  "${2:-outputs/train/mvtcn}" --policy.shuffle_channels=true "${@:3}"
