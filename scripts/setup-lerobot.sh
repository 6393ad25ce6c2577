#!/usr/bin/env bash
# Creates .venv-lerobot, the optional venv in which tests/test_export_lerobot.py opens an exported
# dataset with LeRobot's own LeRobotDataset. It is separate from .venv because lerobot 0.4.x pins
# torch<2.11 and rerun-sdk<0.27, which conflict with the project's pins. Safe to re-run: it only
# reinstalls when the pins below change. Torch comes from PyPI (with its CUDA libraries), the only
# Python registry this kind of machine reaches.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv-lerobot
PINS=(lerobot==0.4.4 torch==2.10.0 torchvision==0.25.0 torchcodec==0.10.0)

need_apt=()
python3 -c "import venv, ensurepip" 2>/dev/null || need_apt+=(python3-venv)
# torchcodec, LeRobot's default video decoder, loads FFmpeg's shared libraries from the system.
dpkg-query -W -f='${Status}' ffmpeg 2>/dev/null | grep -q "install ok installed" || need_apt+=(ffmpeg)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup-lerobot: installing Debian packages: ${need_apt[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_apt[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup-lerobot: creating $VENV"
  python3 -m venv "$VENV"
fi

stamp="$VENV/.pins.sha256"
want=$(printf '%s\n' "${PINS[@]}" | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup-lerobot: installing ${PINS[*]}"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q "${PINS[@]}"
  echo "$want" > "$stamp"
fi
echo "setup-lerobot: done"
