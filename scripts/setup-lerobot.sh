#!/usr/bin/env bash
# Creates .venv-lerobot, in which tests/test_export_lerobot.py opens an exported dataset with
# LeRobot's own LeRobotDataset. scripts/setup.sh runs it after making .venv; safe to re-run: it
# only reinstalls when the pins below change.
#
# lerobot 0.4.4 pins torch<2.11, torchvision<0.26, rerun-sdk<0.27 and torchcodec<0.11, which
# conflict with .venv's pins, and a venv of its own with PyPI's torch (its CUDA libraries
# included) was 8.3 GB. So this venv holds lerobot (without its declared dependencies) and the
# packages its dataset code imports, and reads torch, torchvision, numpy, pandas and pyarrow from
# .venv (a .pth file after its own site-packages): LeRobotDataset then runs on .venv's torch 2.13,
# past lerobot's pin, which the test shows it reads correctly. torchcodec 1.0.0 is the release
# built for torch 2.13 (LeRobot's PyAV fallback needs torchvision.io.VideoReader, which
# torchvision 0.28 no longer has); it loads FFmpeg's shared libraries (Debian's ffmpeg, which
# scripts/setup.sh installs).
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv-lerobot
PROJECT_VENV=.venv
NO_DEPS_PINS=(lerobot==0.4.4 torchcodec==1.0.0)
# What lerobot.datasets imports beyond .venv's packages, within lerobot 0.4.4's declared ranges.
PINS=(datasets==4.8.5 huggingface-hub==0.35.3 av==15.1.0 accelerate==1.16.0 jsonlines==4.0.0
  deepdiff==8.6.2 einops==0.8.2 packaging==25.0 draccus==0.10.0 termcolor==3.4.0)

[ -x "$PROJECT_VENV/bin/python" ] || { echo "setup-lerobot: run scripts/setup.sh first ($PROJECT_VENV)" >&2; exit 1; }
dpkg-query -W -f='${Status}' ffmpeg 2>/dev/null | grep -q "install ok installed" || {
  echo "setup-lerobot: Debian's ffmpeg is missing (torchcodec loads its libraries): scripts/setup.sh installs it" >&2
  exit 1
}

CONSTRAINTS=scripts/lerobot-constraints.txt  # everything else it holds, pinned

stamp="$VENV/.pins.sha256"
# .venv's pins count too: they are what this venv reads through the .pth and resolves against.
want=$( (printf '%s\n' "${NO_DEPS_PINS[@]}" "${PINS[@]}"; cat "$CONSTRAINTS" requirements.txt) | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  rm -rf "$VENV"  # a venv of an older layout (its own torch) is not reused
  echo "setup-lerobot: creating $VENV (${NO_DEPS_PINS[*]})"
  python3 -m venv "$VENV"
fi
# Written on every run: it names .venv's site-packages by absolute path (a moved checkout).
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
"$PROJECT_VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])" \
  > "$site/zz_project_venv.pth"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  "$VENV/bin/python" -m pip install -q --no-deps "${NO_DEPS_PINS[@]}"
  # pip sees .venv's packages through the .pth and warns about their pins, unrelated to these.
  if ! log=$("$VENV/bin/python" -m pip install -q -c "$CONSTRAINTS" "${PINS[@]}" 2>&1); then
    echo "$log" >&2
    exit 1
  fi
  # LeRobot's dataset class loads, and on .venv's torch stack (pip installed no copy of its own).
  "$VENV/bin/python" - "$PWD/$PROJECT_VENV" <<'PY'
import sys

import numpy, pandas, pyarrow, torch, torchvision  # noqa: E401
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: F401

stray = [m.__name__ for m in (numpy, pandas, pyarrow, torch, torchvision) if not m.__file__.startswith(sys.argv[1] + "/")]
if stray:
    sys.exit(f"setup-lerobot: {', '.join(stray)} not from {sys.argv[1]}")
PY
  echo "$want" > "$stamp"
fi
echo "setup-lerobot: done"
