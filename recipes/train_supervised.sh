#!/usr/bin/env bash
# Supervised-only baseline: regression of the end-effector position, no time-contrastive term (tcn_weight 0).
#
#   bash recipes/train_supervised.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# One frame per sample (batch 32), the same network, steps, validation and early stopping as train_tcn.sh, so
# the difference between the runs is the TCN loss (and the data layout it needs).
set -euo pipefail
LOSS=supervised BATCH=${BATCH:-32} exec bash "$(dirname "$0")/train_tcn.sh" "${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR]}" \
  "${2:-outputs/train/supervised}" "${@:3}"
