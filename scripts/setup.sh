#!/usr/bin/env bash
# Set up TypeTele on a fresh Debian/Ubuntu machine: system packages, ./.venv, the package,
# and where the robot models are. Safe to run again; it only does what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
APT_PACKAGES=(libegl1 libgl1 libgles2 libosmesa6 ffmpeg espeak-ng chromium)

need_apt=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "[setup] installing system packages: ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# torch is pinned exactly: this version is the CPU wheel (a looser pin pulls a large CUDA build).
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[dev,voice-test,hardware,realsense]"

# Robot models: an offline mirror beside the repository wins; otherwise mujoco-menagerie downloads.
env_file=.venv/etc/typetele/robots.env
mkdir -p "$(dirname "$env_file")"
: > "$env_file"
for candidate in "${TYPETELE_SHARED_ROBOTS:-}" ../shared/robots ./shared/robots; do
  if [ -n "$candidate" ] && [ -d "$candidate/menagerie" ]; then
    root=$(cd "$candidate" && pwd)
    echo "MENAGERIE_ROOT=$root/menagerie" >> "$env_file"
    echo "TYPETELE_ROBOT_ASSETS=$root" >> "$env_file"
    echo "[setup] robot models: $root"
    break
  fi
done
[ -s "$env_file" ] || echo "[setup] no offline robot folder found; models will be downloaded by mujoco-menagerie"
echo "[setup] done: .venv/bin/typetele is ready"
