#!/usr/bin/env bash
# Installs expcap's build and run dependencies from Debian packages, only those missing.
# Idempotent: when everything is present it only runs dpkg-query (well under a second).
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libopencv-dev libeigen3-dev libceres-dev
  libavformat-dev libavcodec-dev libswscale-dev libswresample-dev libavutil-dev libx264-dev ffmpeg
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libsqlite3-dev libsqlitecpp-dev sqlite3
  libdlib-dev libdlib-data
  libcairo2-dev fonts-dejavu-core
  mecab mecab-ipadic-utf8 libmecab-dev libespeak-ng-dev espeak-ng
  libssl-dev
  clang libclang-rt-14-dev parallel
  ccache time bc python3
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
