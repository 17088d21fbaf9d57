"""Helpers of the loopback tests of the ch. 4 real backends (Net F/T over UDP, rosbridge, rehearsal servers)."""

import time


def wait_for(cond, cap=5.0):
    """Poll ``cond()`` every 2 ms until it holds or ``cap`` seconds pass; its last value."""
    end = time.monotonic() + cap
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.002)
    return cond()
