"""A test-only thesis chapter (98) for ``softlab reproduce``: the fake engine method's protocols, one never built.

Loaded as a plugin (in-process, or by ``SOFTLAB_EXTRA_PLUGINS=fake_thesis`` with this folder on the path);
``FAKE_THESIS_FILES`` (paths joined by os.pathsep) adds more data files.
"""

import os
from pathlib import Path

from softlab.hookspecs import hookimpl

DATA = Path(__file__).with_name("thesis_ch98.yaml")


@hookimpl
def thesis_results():
    extra = os.environ.get("FAKE_THESIS_FILES")
    return [DATA] + ([Path(p) for p in extra.split(os.pathsep)] if extra else [])
