#!/usr/bin/env bash
# Supervised-only baseline: regression of the end-effector position, no time-contrastive term (tcn_weight 0).
#
#   bash recipes/train_supervised.sh DATASET_ROOT [OUTPUT_DIR] [extra lerobot-train flags...]
#
# Same network, data layout (anchor + triplet frames, all regressed), steps and validation as train_tcn.sh,
# so the difference between the two runs is the TCN loss alone.
set -euo pipefail
LOSS=supervised exec bash "$(dirname "$0")/train_tcn.sh" "${1:?usage: $0 DATASET_ROOT [OUTPUT_DIR]}" \
  "${2:-outputs/train/supervised}" "${@:3}"
