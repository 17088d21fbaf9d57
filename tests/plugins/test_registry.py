"""The plugin manager: registries, duplicates, unknown names, allow- and block-lists."""

import sys
import textwrap
from importlib import metadata

import pytest
from pydantic import BaseModel, ConfigDict, Field

from softlab import plugins as plugins_mod
from softlab.errors import PluginError
from softlab.hookspecs import hookimpl
from softlab.plugins import PluginManager


def make_plugin(kind_hook: str, *classes):
    class P:
        pass

    def hook(register):
        for c in classes:
            register(c)

    setattr(P, kind_hook, staticmethod(hookimpl(hook)))
    return P


class Gripper:
    name = "jaw_gripper"
    summary = "A jaw gripper."

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        width: float = Field(0.1, description="max opening (m)")


class Gripper2:
    name = "jaw_gripper"
    summary = "Another with the same name."


def test_registers_and_lists_with_options_schema():
    pm = PluginManager(load_entry_points=False)
    pm.add(make_plugin("register_grippers", Gripper), name="lab")
    item = pm.get("gripper", "jaw_gripper")
    assert item.cls is Gripper and item.plugin == "lab" and item.origin == "local"
    d = item.to_dict()
    assert d["kind"] == "gripper" and d["summary"] == "A jaw gripper."
    assert d["options"]["properties"]["width"]["description"] == "max opening (m)"


def test_duplicate_name_names_both_plugins():
    pm = PluginManager(load_entry_points=False)
    pm.add(make_plugin("register_grippers", Gripper), name="lab_a")
    pm.add(make_plugin("register_grippers", Gripper2), name="lab_b")
    with pytest.raises(PluginError) as err:
        pm.registry("gripper")
    text = str(err.value)
    assert "lab_a" in text and "lab_b" in text and "jaw_gripper" in text


def test_unknown_name_lists_installed_and_nearest():
    pm = PluginManager(load_entry_points=False)
    pm.add(make_plugin("register_grippers", Gripper), name="lab")
    with pytest.raises(PluginError) as err:
        pm.get("gripper", "jaw_griper")
    assert "did you mean 'jaw_gripper'" in str(err.value)
    with pytest.raises(PluginError):
        pm.get("grpper", "x")


def test_same_name_in_different_kinds_is_fine():
    class Arm:
        name = "jaw_gripper"

    pm = PluginManager(load_entry_points=False)
    pm.add(make_plugin("register_grippers", Gripper), name="a")
    pm.add(make_plugin("register_arms", Arm), name="b")
    assert pm.get("arm", "jaw_gripper").cls is Arm


def test_class_without_name_is_refused():
    class Nameless:
        pass

    pm = PluginManager(load_entry_points=False)
    pm.add(make_plugin("register_methods", Nameless), name="x")
    with pytest.raises(PluginError, match="without a string `name`"):
        pm.registries


@pytest.fixture
def fake_entry_points(tmp_path, monkeypatch):
    """Two installed plugin modules declared in the 'softlab' entry-point group."""
    for mod in ("labplug_a", "labplug_b"):
        (tmp_path / f"{mod}.py").write_text(
            textwrap.dedent(
                f"""
                from softlab.hookspecs import hookimpl

                class Thing:
                    name = "{mod}_method"
                    summary = "from {mod}"

                @hookimpl
                def register_methods(register):
                    register(Thing)
                """
            )
        )
    monkeypatch.syspath_prepend(str(tmp_path))
    eps = [
        metadata.EntryPoint(name="a", value="labplug_a", group="softlab"),
        metadata.EntryPoint(name="b", value="labplug_b", group="softlab"),
        metadata.EntryPoint(name="broken", value="labplug_missing", group="softlab"),
    ]
    monkeypatch.setattr(plugins_mod, "_entry_points", lambda group: eps if group == "softlab" else [])
    yield
    for mod in ("labplug_a", "labplug_b"):
        sys.modules.pop(mod, None)


def test_entry_points_load_and_broken_ones_are_reported(fake_entry_points, monkeypatch):
    monkeypatch.delenv("SOFTLAB_PLUGINS", raising=False)
    monkeypatch.delenv("SOFTLAB_DISABLE_PLUGINS", raising=False)
    pm = PluginManager()
    assert pm.registry("method").names() == ["labplug_a_method", "labplug_b_method"]
    assert "broken" in pm.failed and "labplug_missing" in pm.failed["broken"]


def test_allow_list(fake_entry_points, monkeypatch):
    monkeypatch.setenv("SOFTLAB_PLUGINS", "b")
    pm = PluginManager()
    assert pm.registry("method").names() == ["labplug_b_method"]
    assert pm.failed == {}


def test_block_list(fake_entry_points, monkeypatch):
    monkeypatch.delenv("SOFTLAB_PLUGINS", raising=False)
    monkeypatch.setenv("SOFTLAB_DISABLE_PLUGINS", "a,broken")
    pm = PluginManager()
    assert pm.registry("method").names() == ["labplug_b_method"]


def test_extra_plugins_from_environment(fake_entry_points, monkeypatch, tmp_path):
    (tmp_path / "labplug_env.py").write_text(
        "from softlab.hookspecs import hookimpl\n"
        "class W:\n    name = 'env_world'\n"
        "@hookimpl\ndef register_worlds(register):\n    register(W)\n"
    )
    monkeypatch.setenv("SOFTLAB_PLUGINS", "")
    monkeypatch.setenv("SOFTLAB_EXTRA_PLUGINS", "labplug_env")
    pm = PluginManager()
    item = pm.get("world", "env_world")
    assert item.origin == "env"
    assert pm.registry("method").names() == []
    sys.modules.pop("labplug_env", None)


def test_builtin_plugins_load_without_failures():
    """Every built-in entry point declared in pyproject.toml imports and registers."""
    pm = PluginManager()
    assert pm.failed == {}, pm.failed
    builtin = [i for i in pm.all() if i.origin == "builtin"]
    assert builtin, "no built-in plugin registered anything"
    for item in builtin:
        assert item.summary, f"{item.kind} {item.name} has no summary"


def test_device_options_from_instance_or_mapping():
    from softlab.hardware.interfaces import DevicePlugin

    class Dev(DevicePlugin):
        name = "dev"

        class Options(BaseModel):
            model_config = ConfigDict(extra="forbid")
            rate_hz: float = Field(100.0, gt=0, description="rate (Hz)")

    given = Dev.Options(rate_hz=5)
    assert Dev.options_from(given) is given
    assert Dev.options_from({"rate_hz": 7}).rate_hz == 7
    assert Dev.options_from(None).rate_hz == 100.0
    with pytest.raises(Exception):
        Dev.options_from({"rate": 1})
