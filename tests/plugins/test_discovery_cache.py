"""The plugin discovery cache (softlab.plugin_cache): reused while nothing changed, rebuilt when anything did.

Each case installs small lab plugins as real distributions (a package and
its ``*.dist-info`` with ``entry_points.txt``) in a folder of the test, and
asks a fresh interpreter (``SOFTLAB_PLUGINS`` names only these plugins, the
cache in a folder of the test) what is registered and which plugin modules
it had to import. Then it changes the installation (the code, a version, a
distribution added or removed, the environment, a damaged cache file) and
checks that the next interpreter sees the change.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

PROBE = r"""
import json, sys
from softlab.plugins import PluginManager
pm = PluginManager()
items = [(i.kind, i.name, i.summary, i.version, i.origin) for i in pm.all()]
before = sorted(m for m in sys.modules if m.startswith("labplug"))
out = {"items": items, "imported_listing": before, "failed": pm.failed}
if "--cls" in sys.argv:
    out["cls"] = [i.cls.__qualname__ for i in pm.all()]
if "--hook" in sys.argv:
    impls = pm.hookimpls("validate_protocol")
    out["hook_plugins"] = sorted(i.plugin_name for i in impls)
    out["imported_hook"] = sorted(m for m in sys.modules if m.startswith("labplug"))
print(json.dumps(out))
"""

PLUGIN = '''"""A lab plugin for the cache tests."""
from softlab.api import Method, TrialResult
from softlab.hookspecs import hookimpl


class {cls}(Method):
    name = "{name}"
    summary = "{summary}"

    def run_trial(self, ctx):
        return TrialResult(success=True)


@hookimpl
def register_methods(register):
    register({cls})
{extra}'''

VALIDATE = '''

@hookimpl
def validate_protocol(protocol):
    return []
'''


def install(site: Path, dist: str, version: str, summary: str = "one", extra: str = "") -> None:
    """A distribution `dist` (module of the same name) with one method plugin, as pip would lay it out."""
    for old in site.glob(f"{dist}-*.dist-info"):
        for f in old.iterdir():
            f.unlink()
        old.rmdir()
    (site / f"{dist}.py").write_text(PLUGIN.format(cls=dist.title(), name=f"{dist}_method", summary=summary,
                                                    extra=extra))
    info = site / f"{dist}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text(f"[softlab]\n{dist} = {dist}\n")


def uninstall(site: Path, dist: str) -> None:
    for old in site.glob(f"{dist}-*.dist-info"):
        for f in old.iterdir():
            f.unlink()
        old.rmdir()
    (site / f"{dist}.py").unlink()


@pytest.fixture
def lab(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    cache = tmp_path / "cache"

    def run(*flags, plugins="labplug_a,labplug_b", env=None):
        e = {**os.environ, "PYTHONPATH": str(site), "SOFTLAB_CACHE_DIR": str(cache), "SOFTLAB_PLUGINS": plugins}
        e.pop("SOFTLAB_NO_CACHE", None)
        e.pop("SOFTLAB_EXTRA_PLUGINS", None)
        e.update(env or {})
        out = subprocess.run([sys.executable, "-c", PROBE, *flags], capture_output=True, text=True, env=e,
                             timeout=120)
        assert out.returncode == 0, out.stderr[-3000:]
        return json.loads(out.stdout.strip().splitlines()[-1])

    return site, cache, run


def names(out):
    return sorted((k, n, s, v) for k, n, s, v, _ in out["items"])


def _touch_later(path: Path) -> None:
    """A later modification time even on a coarse-clock file system."""
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))


def test_second_run_lists_from_the_cache_without_importing_plugins(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    first = run()
    assert names(first) == [("method", "labplug_a_method", "alpha", "1.0")]
    assert first["imported_listing"] == ["labplug_a"]  # the first run imports it and writes the cache
    assert list(cache.glob("plugins-*.json"))
    second = run("--cls")
    assert names(second) == names(first)
    assert second["imported_listing"] == []  # listing from the cache: nothing imported
    assert second["cls"] == ["Labplug_A"]  # a class used: imported then


def test_changed_code_is_seen(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    run()
    src = site / "labplug_a.py"
    src.write_text(src.read_text().replace('summary = "alpha"', 'summary = "alpha, edited in place"'))
    _touch_later(src)
    assert names(run()) == [("method", "labplug_a_method", "alpha, edited in place", "1.0")]


def test_upgrade_add_and_remove_a_distribution(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    run()
    install(site, "labplug_a", "2.0", "alpha")  # upgraded: a new dist-info folder
    assert names(run()) == [("method", "labplug_a_method", "alpha", "2.0")]
    install(site, "labplug_b", "0.1", "beta")  # a second distribution installed
    assert names(run()) == [("method", "labplug_a_method", "alpha", "2.0"),
                            ("method", "labplug_b_method", "beta", "0.1")]
    uninstall(site, "labplug_a")
    out = run()
    assert names(out) == [("method", "labplug_b_method", "beta", "0.1")]
    assert out["failed"] == {}


def test_the_environment_is_part_of_the_key(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    install(site, "labplug_b", "1.0", "beta")
    assert len(run()["items"]) == 2
    assert [n for _, n, *_ in run(env={"SOFTLAB_DISABLE_PLUGINS": "labplug_b"})["items"]] == ["labplug_a_method"]
    assert [n for _, n, *_ in run(plugins="labplug_b")["items"]] == ["labplug_b_method"]
    assert len(run()["items"]) == 2


def test_a_damaged_or_disabled_cache_is_a_miss_not_an_error(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    run()
    for f in cache.glob("plugins-*.json"):
        f.write_text("{not json")
    out = run()
    assert names(out) == [("method", "labplug_a_method", "alpha", "1.0")] and out["imported_listing"] == ["labplug_a"]
    assert run()["imported_listing"] == []  # rewritten
    assert run(env={"SOFTLAB_NO_CACHE": "1"})["imported_listing"] == ["labplug_a"]


def test_a_class_gone_behind_the_keys_back_is_a_clear_error_and_clears_the_cache(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    run(plugins="labplug_a")
    (f,) = cache.glob("plugins-*.json")
    data = json.loads(f.read_text())
    data["registry"]["classes"][0]["qualname"] = "Gone"
    f.write_text(json.dumps(data))
    e = {**os.environ, "PYTHONPATH": str(site), "SOFTLAB_CACHE_DIR": str(cache), "SOFTLAB_PLUGINS": "labplug_a"}
    code = ("from softlab.plugins import PluginManager\nfrom softlab.errors import PluginError\n"
            "try:\n    PluginManager().get('method', 'labplug_a_method').cls\n"
            "except PluginError as exc:\n    print('error:', exc.message)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=120)
    assert "no longer at labplug_a.Gone" in out.stdout, out.stdout + out.stderr
    assert json.loads(f.read_text()).get("registry") is None
    assert run(plugins="labplug_a")["imported_listing"] == ["labplug_a"]  # rebuilt


def test_hookimpls_imports_only_the_plugins_that_implement_the_hook(lab):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha", extra=VALIDATE)
    install(site, "labplug_b", "1.0", "beta")
    full = run("--hook")
    assert full["hook_plugins"] == ["labplug_a"]
    cached = run("--hook")
    assert cached["imported_listing"] == []
    assert cached["hook_plugins"] == ["labplug_a"] and cached["imported_hook"] == ["labplug_a"]


def test_command_groups_come_from_the_cache_and_follow_installs(lab, tmp_path):
    site, cache, run = lab
    install(site, "labplug_a", "1.0", "alpha")
    code = "import json\nfrom softlab.plugins import command_groups\nprint(json.dumps(sorted(command_groups())))"
    e = {**os.environ, "PYTHONPATH": str(site), "SOFTLAB_CACHE_DIR": str(cache)}

    def groups():
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=120)
        assert out.returncode == 0, out.stderr[-2000:]
        return json.loads(out.stdout)

    base = groups()
    info = next(site.glob("labplug_a-*.dist-info"))
    (info / "entry_points.txt").write_text("[softlab]\nlabplug_a = labplug_a\n[softlab.commands]\nlabcmd = labplug_a:app\n")
    time.sleep(0.01)
    _touch_later(info)
    assert groups() == sorted([*base, "labcmd"])
