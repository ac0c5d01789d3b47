#!/usr/bin/env bash
# Debian packages the full test suite uses: a PostgreSQL server, Chromium (report screenshots),
# OSMesa/EGL (offscreen MuJoCo rendering) and ffmpeg (videos). Needs root (or sudo).
set -euo pipefail
sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
pkgs=(postgresql chromium libosmesa6 libegl1 libgl1 ffmpeg)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi
