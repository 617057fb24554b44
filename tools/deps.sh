#!/usr/bin/env bash
# Installs what building and testing nuc needs on Debian 12, only if it is missing.
# Usage: tools/deps.sh [extra Debian packages...]
set -euo pipefail
need=(g++ cmake make libeigen3-dev libnanoflann-dev doctest-dev "$@")
missing=()
for p in "${need[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
