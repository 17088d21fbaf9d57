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
# System packages some tests need, by group: each is checked before the stamp (a fresh machine with an
# old venv still gets them) and quick when present; installed with apt-get where we are root or have
# password-less sudo, otherwise named. A group is installed on its own, so a package one distribution
# lacks (chromium is a snap on Ubuntu) does not keep the others out. SOFTLAB_SKIP_SYSTEM_PACKAGES=1 skips
# the step (the tests that need them then skip outside CI).
apt_group() {  # apt_group WHAT PACKAGES...: install PACKAGES for WHAT, or say how
  local what=$1; shift
  local sudo=""
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup: $what need the Debian packages $* (or their equivalents here); they skip without them, outside CI" >&2
    return 0
  fi
  if [ "$(id -u)" != 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo="sudo -n"; else
      echo "setup: $what need: sudo apt-get install $* (they skip without it, outside CI)" >&2
      return 0
    fi
  fi
  echo "setup: installing for $what: $*"
  # the package lists are fetched only when the install cannot find the packages
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$@" >/dev/null \
    || { $sudo apt-get update -q >/dev/null \
         && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$@" >/dev/null; } \
    || echo "setup: apt-get could not install $*; $what will skip (outside CI)" >&2
}
# the Mag-Gripper firmware tests (thesis ch. 3): avr-gcc builds the firmware, simavr runs it
avr_tools_present() {
  command -v avr-gcc >/dev/null 2>&1 && command -v pkg-config >/dev/null 2>&1 \
    && [ -f /usr/lib/avr/include/avr/io.h ] && pkg-config --exists simavr 2>/dev/null \
    && pkg-config --exists libelf 2>/dev/null
}
if [ -z "${SOFTLAB_SKIP_SYSTEM_PACKAGES:-}" ]; then
  avr_tools_present || apt_group "the Mag-Gripper firmware tests" \
    gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config
  # chromium: the headless rendering test of `softlab report` (tests/report/test_chromium.py) and the ch. 5
  # capture page's end-to-end tests (tests/ch5_capture/), driven over CDP: no browser download
  command -v chromium >/dev/null 2>&1 || apt_group "the headless-browser tests (report, ch. 5 capture page)" chromium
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
