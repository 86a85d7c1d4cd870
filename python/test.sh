#!/usr/bin/env bash
# Builds the Python package into a fresh virtual environment and runs its tests (PettingZoo's
# API and seed tests, vectorised against single games, the selectors, a Ray sweep on a local
# cluster, bad input). Reuses the workspace's build folder, so after `cargo test --release` it
# compiles only the extension itself.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$(mktemp -d)/venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.16,<2"
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/../target}" \
    "$venv/bin/pip" install --quiet --disable-pip-version-check "$here[test,ray]"
# From the tests folder, so that `import berteam` (here and in Ray's workers) is the installed
# package, not the source folder.
cd "$here/tests"
"$venv/bin/python" -m pytest -q -p no:cacheprovider .
