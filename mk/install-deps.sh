#!/usr/bin/env bash
# Installs the Debian packages the build and tests need, only those missing (a second run installs nothing).
set -euo pipefail
pkgs=(gcc make pkg-config libode-dev libcmocka-dev valgrind clang libclang-rt-14-dev
      gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
      can-utils qemu-system-x86 busybox-static kmod iproute2 xz-utils
      libjansson-dev python3 python3-venv)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
