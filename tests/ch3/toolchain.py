"""The rule for the firmware tests when the toolchain is missing: skip with the reason, or fail under CI."""

import pytest

DEBIAN = "gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config"


def require_tools(missing: list[str], env) -> None:
    """Nothing when ``missing`` is empty; else ``pytest.fail`` when ``env`` has CI set, ``pytest.skip`` otherwise."""
    if not missing:
        return
    msg = (f"the Mag-Gripper firmware tests need {', '.join(missing)} "
           f"(Debian: {DEBIAN}; scripts/setup.sh installs them)")
    if env.get("CI"):
        pytest.fail(msg + ": under CI they must run, never skip")
    pytest.skip(msg)
