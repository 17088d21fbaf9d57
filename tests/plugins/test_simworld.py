"""The shared devices' sim backends need a simulated world: one check (softlab_plugins.simworld), one clear error."""

import pytest

from softlab.errors import SoftlabError
from softlab_plugins.arms.velocity_arm import VelocityArm
from softlab_plugins.sensors.netft import NetFT


@pytest.mark.parametrize("device", [VelocityArm, NetFT])
@pytest.mark.parametrize("world", [None, object()])
def test_a_sim_backend_without_a_simulated_world_is_a_clear_error(device, world):
    with pytest.raises(SoftlabError) as exc:
        device.build(device.Options(), "sim", world, "role")
    assert f"'{device.name}'" in str(exc.value) and "simulated world" in str(exc.value)
    assert "cooperative_transport_world" in (exc.value.hint or "")
