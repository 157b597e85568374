#!/usr/bin/env bash
# Create the virtual environment and install projscore with its test extras.
# open3d needs the system library libusb-1.0; install it with apt when missing.
set -euo pipefail
PYTHON=${1:-python3}
VENV=${2:-.venv}
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    echo "setup: installing libusb-1.0-0 (needed by open3d)"
    SUDO=""
    if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
echo "setup: installing projscore and its test extras into $VENV"
"$VENV/bin/python" -m pip install -q -e ".[test]"
"$VENV/bin/python" -c "import open3d, cv2, trimesh, h5py" || {
    echo "setup: open3d/cv2/trimesh/h5py failed to import" >&2; exit 1; }
