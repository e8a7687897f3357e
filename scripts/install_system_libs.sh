#!/usr/bin/env bash
# Installs the shared libraries Open3D loads at import time, when missing and when we can (Debian/Ubuntu).
set -uo pipefail
needed=(libusb-1.0-0 libgl1 libgomp1)
missing=()
for pkg in "${needed[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
    echo "warning: cannot install ${missing[*]} (no apt-get); Open3D may fail to import" >&2
    exit 0
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo="sudo -n"; else
        echo "warning: not root: install ${missing[*]} with apt-get for Open3D" >&2
        exit 0
    fi
fi
echo "installing system libraries: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get install -y -q "${missing[@]}" >/dev/null 2>&1 \
    || { $sudo apt-get update -q >/dev/null 2>&1 && $sudo apt-get install -y -q "${missing[@]}" >/dev/null; } \
    || echo "warning: apt-get could not install ${missing[*]}; Open3D may fail to import" >&2
