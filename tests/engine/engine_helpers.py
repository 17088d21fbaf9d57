"""Helpers for the engine tests (a module of its own: `conftest` names clash between test folders)."""


def final_rows(store_path, run_id):
    from softlab.store.read import read_store

    with read_store(store_path) as r:
        return [x for x in r.trial_rows(run_id) if x["final"]]


class Box(dict):
    """A dict whose "h" (the engine handle) blocks until the test has stored it: observers may be called
    on the engine's thread before start() has returned to the test."""

    def __init__(self, *a, **k):
        import threading

        super().__init__(*a, **k)
        self._ready = threading.Event()

    def __setitem__(self, key, value):
        super().__setitem__(key, value)
        if key == "h":
            self._ready.set()

    def __getitem__(self, key):
        if key == "h":
            self._ready.wait(30)
        return super().__getitem__(key)
