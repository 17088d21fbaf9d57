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
# System packages for the Mag-Gripper firmware tests (thesis ch. 3): avr-gcc builds the firmware,
# simavr runs it. Checked before the stamp (a fresh machine with an old venv still gets them) and
# quick when present; installed with apt-get where we are root or have password-less sudo, otherwise
# named. SOFTLAB_SKIP_SYSTEM_PACKAGES=1 skips the step (the firmware tests then skip outside CI).
# chromium: the headless rendering test of `softlab report` (tests/report/test_chromium.py)
AVR_DEBS="gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config chromium"
avr_tools_present() {
  command -v avr-gcc >/dev/null 2>&1 && command -v pkg-config >/dev/null 2>&1 \
    && [ -f /usr/lib/avr/include/avr/io.h ] && pkg-config --exists simavr 2>/dev/null \
    && pkg-config --exists libelf 2>/dev/null && command -v chromium >/dev/null 2>&1
}
if [ -z "${SOFTLAB_SKIP_SYSTEM_PACKAGES:-}" ] && ! avr_tools_present; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""
    if [ "$(id -u)" != 0 ]; then
      if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then SUDO="sudo -n"; else SUDO="none"; fi
    fi
    if [ "$SUDO" != none ]; then
      echo "setup: installing the firmware toolchain and simulator ($AVR_DEBS)"
      # the package lists are fetched only when the install cannot find the packages
      # shellcheck disable=SC2086
      $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $AVR_DEBS >/dev/null \
        || { $SUDO apt-get update -q >/dev/null \
             && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $AVR_DEBS >/dev/null; } \
        || echo "setup: apt-get could not install $AVR_DEBS; the Mag-Gripper firmware tests will skip (outside CI)" >&2
    else
      echo "setup: the Mag-Gripper firmware tests need: sudo apt-get install $AVR_DEBS (they skip without it, outside CI)" >&2
    fi
  else
    echo "setup: the Mag-Gripper firmware tests need avr-gcc, avr-libc, simavr with its headers (libsimavr), libelf" \
         "and pkg-config (Debian: $AVR_DEBS); they skip without them, outside CI" >&2
  fi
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
