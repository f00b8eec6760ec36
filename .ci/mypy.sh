#!/usr/bin/env bash
# Type-check pyrosynth.recon and pyrosynth.sim.physics with mypy (configured in pyproject.toml).
# The repository root is the package `pyrosynth` (setuptools package-dir), which mypy cannot map by
# itself: it reads the checkout through a symbolic link named pyrosynth in a temporary folder.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
VENV="$(cd "${1:-$root/.venv}" && pwd)"  # absolute: mypy runs from a temporary folder
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
ln -s "$root" "$tmp/pyrosynth"
cd "$tmp"
"$VENV/bin/mypy" --config-file "$root/pyproject.toml" --cache-dir "$tmp/.mypy_cache" \
    -p pyrosynth.recon -p pyrosynth.sim.physics
