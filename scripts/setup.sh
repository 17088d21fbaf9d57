#!/usr/bin/env bash
# Create (or update) the project's virtual environment in .venv.
#
# torch is installed first and pinned: a bare `torch` requirement resolved on
# its own may pull a multi-GB CUDA build. SOFTLAB_TORCH overrides the pin,
# SOFTLAB_TORCH_INDEX the index (e.g. https://download.pytorch.org/whl/cpu).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.softlab-installed
want="$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
TORCH=${SOFTLAB_TORCH:-torch==2.13.0}
if [ -n "${SOFTLAB_TORCH_INDEX:-}" ]; then
  .venv/bin/pip install -q --index-url "$SOFTLAB_TORCH_INDEX" "$TORCH"
else
  .venv/bin/pip install -q "$TORCH"
fi
.venv/bin/pip install -q -e ".[dev]"
echo "$want" > "$stamp"
