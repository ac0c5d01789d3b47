#!/usr/bin/env bash
# Debian packages the full test suite uses that pip cannot carry: Chromium (the report's screenshot
# tests) and EGL / OSMesa (offscreen MuJoCo rendering). PostgreSQL (the pgserver wheel) and FFmpeg (the
# imageio-ffmpeg wheel) come with `pip install -e ".[test]"`. Needs root (or sudo).
set -euo pipefail
sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
pkgs=(chromium libosmesa6 libegl1 libgl1)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi
