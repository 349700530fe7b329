#!/usr/bin/env bash
# The left-out arm's error against the labelled frames `rtcn adapt` fine-tunes on (0, 10, 60, 240): a policy
# that never trained on ARM (a fold of recipes/unseen_arm.sh), adapted on ARM's first episodes in DATA, then
# `rtcn eval` on ARM's last episodes (the same ones the fold's unseen eval watched; never adapted on).
# benchmarks/adapt_curve.py writes the table and the curve (docs/learning.md, docs/figures/adapt_curve.png).
#
#   POLICY=outputs/unseen_arm/train/no_UR5e DATA=outputs/unseen_arm/dataset bash recipes/adapt_curve.sh
#   STEPS=2 FRAMES_LIST="0 10" POLICY=... DATA=... OUT=/tmp/curve RESULTS_TITLE= bash recipes/adapt_curve.sh  # smoke
#
set -euo pipefail
cd "$(dirname "$0")/.."

POLICY=${POLICY:?POLICY: a policy that never trained on ARM}
DATA=${DATA:?DATA: a collection with ARM episodes}
ARM=${ARM:-UR5e}
OUT=${OUT:-outputs/adapt_curve}
STEPS=${STEPS:-300}
LR=${LR:-}  # rtcn adapt --lr (unset: its default, a tenth of the policy's own)
FRAMES_LIST=${FRAMES_LIST:-"0 10 60 240"}  # labelled frames: 10 from one episode, else whole episodes
UNSEEN_SPLIT=${UNSEEN_SPLIT:-0.5}  # ARM's watched episodes: the last ceil(n x UNSEEN_SPLIT), as unseen_arm.sh
WORKERS=${WORKERS:-2}
RESULTS_TITLE=${RESULTS_TITLE-"Adapting to a new arm: $ARM's error against its labelled frames"}
FIGURE=${FIGURE:-adapt_curve.png}  # under docs/figures/
PY=${PY:-.venv/bin/python}
RTCN=${RTCN:-.venv/bin/rtcn}
export MUJOCO_GL=${MUJOCO_GL:-egl}
REPO_ID=local/rtcn_adapt
EPISODES= FRAMES= IMAGE_SIZE=  # stage.sh's collection budget: this recipe collects nothing
source recipes/stage.sh

WATCHED=$("$RTCN" episodes --root "$DATA" --robots "$ARM" --held-out "$UNSEEN_SPLIT")
ALL=$("$RTCN" episodes --root "$DATA" --robots "$ARM")
LABELLED=$(tr , '\n' <<< "$ALL" | grep -vxF -f <(tr , '\n' <<< "$WATCHED") | tr '\n' ' ')  # ARM's others, in order
FIRST=${LABELLED%% *}
LENGTH=$("$PY" -c "from rtcn.data.index import read_index; print(read_index('$DATA').lengths[$FIRST])")
for N in $FRAMES_LIST; do
  RUN="$OUT/adapt_$N"
  if [ "$N" = 0 ]; then
    POLICY_N=$POLICY
  else
    if [ "$N" -lt "$LENGTH" ]; then
      SPEC=(--episodes "$FIRST" --frames "$N")
    else
      # shellcheck disable=SC2206  # LABELLED is a word list
      EPS=($LABELLED)
      SPEC=(--episodes "${EPS[@]:0:$((N / LENGTH))}")
    fi
    [ -e "$RUN/pretrained_model" ] || { rm -rf "$RUN"; stage "adapt $N" "$RTCN" adapt --policy "$POLICY" \
      --root "$DATA" --out "$RUN" --steps "$STEPS" ${LR:+--lr "$LR"} "${SPEC[@]}"; }
    POLICY_N=$RUN
  fi
  [ -f "$OUT/eval/$N/metrics.json" ] || stage "eval $N" "$RTCN" eval --policy "$POLICY_N" --root "$DATA" \
    --out "$OUT/eval/$N" --targets "$ARM" --workers "$WORKERS" --episodes ${WATCHED//,/ }
done

if [ -n "$RESULTS_TITLE" ]; then
  # shellcheck disable=SC2086
  "$PY" benchmarks/adapt_curve.py --out "$OUT" --frames $FRAMES_LIST --arm "$ARM" --title "$RESULTS_TITLE" --figure "$FIGURE" \
    --command "POLICY=$POLICY DATA=$DATA ARM=$ARM STEPS=$STEPS${LR:+ LR=$LR} FRAMES_LIST='$FRAMES_LIST' OUT=$OUT FIGURE=$FIGURE bash recipes/adapt_curve.sh"
fi
cat "$TIMES"
