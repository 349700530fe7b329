#!/usr/bin/env bash
# The system libraries rtcn uses beyond its Python packages, checked by `make demo`, `make test` and .ci/run:
# installed with apt-get when some are missing and this user is root, else named in one line, so that a fresh
# machine needs nothing done by hand and a user without root learns what to ask for. make goes on either way
# (video then decodes with PyAV; rendering needs MUJOCO_GL=osmesa); `--require` (CI) fails instead.
set -uo pipefail

# Headless EGL rendering (MuJoCo, MUJOCO_GL=egl) needs Mesa's EGL and DRI drivers.
egl=(libegl1 libgl1-mesa-dri libegl-mesa0)
# torchcodec, LeRobot's fast video decoder, loads the system's FFmpeg (Debian 12's is FFmpeg 5); PyAV's bundled
# copy does not serve it.
ffmpeg=(libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8 libswscale6 libswresample4)

# Prints the packages of "$@" that dpkg does not list as installed: one dpkg-query, so a make pays milliseconds.
missing_of() {
  local installed
  installed=" $(dpkg-query -W -f '${db:Status-Status}:${Package} ' "$@" 2>/dev/null) "
  for pkg in "$@"; do
    [[ $installed == *" installed:$pkg "* ]] || echo "$pkg"
  done
}

# Sets missing, and of it missing_egl and missing_ffmpeg.
check() {
  mapfile -t missing_egl < <(missing_of "${egl[@]}")
  mapfile -t missing_ffmpeg < <(missing_of "${ffmpeg[@]}")
  missing=("${missing_egl[@]}" "${missing_ffmpeg[@]}")
}

command -v dpkg-query >/dev/null || exit 0 # not Debian/Ubuntu: README names what to install
check
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "installing the system packages ${missing[*]}" >&2
  log=$(mktemp) # apt's page of progress, shown only when it fails
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"; } >"$log" 2>&1 ||
    tail -n 5 "$log" >&2
  rm -f "$log"
  check
  [ ${#missing[@]} -eq 0 ] && exit 0
fi

reason=""
[ ${#missing_ffmpeg[@]} -gt 0 ] &&
  reason+="; without FFmpeg 5's libraries LeRobot decodes video with PyAV instead of torchcodec (slower training input)"
[ ${#missing_egl[@]} -gt 0 ] &&
  reason+="; without Mesa's EGL MuJoCo cannot render headless (MUJOCO_GL=osmesa with libosmesa6 is the slower way)"
echo "rtcn: missing system packages, install them as root: apt-get install ${missing[*]}${reason}" >&2
[ "${1:-}" != --require ]
