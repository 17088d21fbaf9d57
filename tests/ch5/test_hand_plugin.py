"""The `human_hand` device plugin: registration, Options, the sim device meeting the Hand protocol."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab.hardware.interfaces import Hand
from softlab.plugins import PluginManager
from softlab_plugins.hands.human_hand import plugin


def test_registered_through_the_hook():
    pm = PluginManager(load_entry_points=False, extra=[("human_hand", plugin)])
    reg = pm.get("hand", "human_hand")
    assert reg.cls is plugin.HumanHand
    assert "posture" in reg.options_schema()["properties"]


def test_sim_device_closure_drives_the_posture():
    cls = plugin.HumanHand
    dev = cls.build(cls.Options(posture="freefinger"), "sim", None, "hand")
    assert isinstance(dev, Hand)
    dev.set_closure(0.0)
    np.testing.assert_allclose(dev.fingertips()["index"] * 1e3, [-24, 155, 0], atol=1e-9)
    dev.set_closure(2.0)  # clipped to 1
    assert dev.closure() == 1.0
    np.testing.assert_allclose(dev.joint_angles()[4:8], [0.0, 0.5, 0.5, 0.5])
    assert dev.writing_plane_ellipse()["semi_axes"][0] > 0
    dev.safe_state()
    dev.close()


def test_options_and_backends_are_checked():
    cls = plugin.HumanHand
    with pytest.raises(Exception):
        cls.Options(posture="pen")
    with pytest.raises(Exception):
        cls.Options(scale=0)
    with pytest.raises(SoftlabError, match="backend"):
        cls.build(cls.Options(), "real", None, "hand")
    dev = cls.build(cls.Options(), "sim", None, "hand")
    for bad in (float("nan"), [], "open"):
        with pytest.raises(SoftlabError):
            dev.set_closure(bad)
