#!/usr/bin/env bash
# Multi-view TCN (n-pairs) + end-effector regression.
#
#   bash recipes/train_mvtcn.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# Positive = the same instant seen by the other camera, negatives = the other pairs of the batch, so only
# frame t is loaded per sample: the cheapest data path, but the batch must hold several instants
# (BATCH >= 16 recommended). Needs two or more cameras. Same validation and early stopping as train_tcn.sh.
set -euo pipefail
LOSS=npairs BATCH=${BATCH:-16} exec bash "$(dirname "$0")/train_tcn.sh" "${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR]}" \
  "${2:-outputs/train/mvtcn}" "${@:3}"
