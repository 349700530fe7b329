# Sourced by the benchmark recipes (benchmark.sh, unseen_arm.sh), with OUT, DATA, RTCN, REPO_ID and the
# collection budget set: `stage NAME CMD...` runs CMD and appends its wall time to OUT/wall_times.md (a resumed
# run appends); `collect_once ROOT [FLAGS...]` collects a dataset into ROOT unless a finished one is there, from
# the cameras CAMERAS names (default: front side), or as CAMERA_FLAGS says (a random rig's flags).
TIMES="$OUT/wall_times.md"
mkdir -p "$OUT"
[ -f "$TIMES" ] || printf '| stage | wall time (min) |\n|---|---|\n' > "$TIMES"

stage() {  # stage NAME CMD...: run CMD, log its wall time
  local name=$1 start=$SECONDS
  shift
  echo "=== $name"
  "$@"
  printf '| %s | %.1f |\n' "$name" "$(echo "($SECONDS - $start) / 60" | bc -l)" >> "$TIMES"
}

collect_once() {  # collect_once ROOT [FLAGS...]: the CAMERAS, randomized every frame, plus FLAGS
  local root=$1
  shift
  if [ ! -f "$root/meta/rtcn_collection.json" ]; then
    rm -rf "$root"  # an unfinished collection: start over
    # shellcheck disable=SC2086  # CAMERAS and CAMERA_FLAGS are word lists
    stage "collect $(basename "$root")" "$RTCN" collect --root "$root" --repo-id "$REPO_ID" --episodes "$EPISODES" \
      --frames "$FRAMES" --image-size "$IMAGE_SIZE" ${CAMERA_FLAGS:---cameras ${CAMERAS:-front side}} --randomize every-frame \
      --workers "$WORKERS" "$@"
  fi
}
