#!/usr/bin/env bash
# Create the virtual environment and install projscore with its test extras, at the versions of
# requirements.lock.
# open3d needs the system library libusb-1.0 and the viewer's browser tests Chromium;
# install them with apt when missing.
set -euo pipefail
PYTHON=${1:-python3}
VENV=${2:-.venv}
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
# Another apt (an unattended upgrade, a second make) may hold the lock: wait for it, up to 5 minutes.
apt_retry() {
    for _ in $(seq 60); do
        "$@" -o DPkg::Lock::Timeout=5 && return 0
        # a failure with no apt holding a lock is a real one (where fuser exists to tell)
        if command -v fuser >/dev/null && ! fuser /var/lib/apt/lists/lock /var/lib/dpkg/lock-frontend >/dev/null 2>&1; then return 1; fi
        sleep 5
    done
    return 1
}
APT_UPDATED=""
apt_install() {
    if [ -z "$APT_UPDATED" ]; then apt_retry $SUDO apt-get update -qq; APT_UPDATED=1; fi
    apt_retry $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    echo "setup: installing libusb-1.0-0 (needed by open3d)"
    apt_install libusb-1.0-0
fi
# The viewer's browser tests drive the system's Chromium (tests/test_viewer.py).
if [ ! -x /usr/bin/chromium ]; then
    echo "setup: installing chromium (for the viewer's browser tests)"
    apt_install chromium
fi
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
# Exact versions with their hashes (requirements.lock, `make lock` regenerates it), installed by uv,
# which pip installs first from requirements-bootstrap.lock (uv itself, with its hashes).
# Bytecode is compiled at install time: where PYTHONDONTWRITEBYTECODE is set, Python never writes it, and
# every process (each command, Dask worker and test worker) would compile numpy, pandas, numba and the
# rest from source again (about 3.5 s of a 5 s import).
"$VENV/bin/python" -m pip install -q --require-hashes --no-deps -r requirements-bootstrap.lock
echo "setup: installing the locked packages (requirements.lock) and projscore into $VENV"
"$VENV/bin/uv" pip install -q --python "$VENV/bin/python" --require-hashes --compile-bytecode -r requirements.lock
"$VENV/bin/uv" pip install -q --python "$VENV/bin/python" --no-deps --no-build-isolation -e .
"$VENV/bin/python" -m compileall -q -j 0 projscore
"$VENV/bin/python" -c "import open3d, cv2, trimesh, h5py" || {
    echo "setup: open3d/cv2/trimesh/h5py failed to import" >&2; exit 1; }
# numba compiles the scoring kernels on first use and caches them beside their source: compile them now,
# so that the first query after set-up answers in seconds (about a minute of compiling, once).
echo "setup: compiling the scoring kernels (projscore warmup)"
"$VENV/bin/python" -m projscore warmup
