"""The plugin manager of tests that run the real engine on fake plugins: one fake module and the built-in criteria."""

from contextlib import contextmanager


@contextmanager
def fake_plugins(module, name):
    """Make a plugin manager of ``module`` (registered as ``name``) and the built-in criteria the current one."""
    from softlab.plugins import PluginManager, set_plugin_manager
    import softlab_plugins.criteria.plugin as criteria

    m = PluginManager(load_entry_points=False)
    m.add(module, name=name)
    m.add(criteria, name="criteria")
    set_plugin_manager(m)
    try:
        yield m
    finally:
        set_plugin_manager(None)
