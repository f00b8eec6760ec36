#!/usr/bin/env bash
# Prepare a fresh Debian machine (as root, or with sudo) for pyrosynth:
#   1. libLLVM 19 from apt (Dr.Jit 1.5's LLVM backend crashes with Debian's libLLVM 14/15), and Debian's chromium
#      (headless, for the report's browser test),
#   2. a virtual environment at $1 (default .venv) with the package (editable) and its test, lint and tomo extras.
# Idempotent: skips what is already there.
set -euo pipefail
VENV="${1:-.venv}"
here="$(cd "$(dirname "$0")" && pwd)"
if ! bash "$here/libllvm.sh" >/dev/null 2>&1; then
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    echo "setup: installing libllvm19 with apt" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libllvm19 >/dev/null
fi
if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    # headless Chromium for the report's browser test (tests/validation/test_report_browser.py)
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    echo "setup: installing chromium with apt (the report's browser test)" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi
PYTHON="${PYTHON:-python3}"
"$PYTHON" - <<'PYEOF'
import sys
if sys.version_info < (3, 11):
    sys.exit(f"setup: pyrosynth needs Python >= 3.11, found {sys.version.split()[0]}")
PYEOF
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating virtual environment $VENV" >&2
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
"$VENV/bin/python" -m pip install -q -e ".[test,lint,tomo]"
echo "setup: done ($("$VENV/bin/python" -c 'import mitsuba; print("mitsuba", mitsuba.__version__)'))" >&2
