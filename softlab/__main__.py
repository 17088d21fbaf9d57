"""`python -m softlab` runs the same CLI as the `softlab` console script.

``python -m`` puts the current directory first on ``sys.path``: a file there
named like one of softlab's dependencies, or like a module in
``SOFTLAB_EXTRA_PLUGINS``, would run with the user's rights. softlab never
imports from the current directory implicitly, so that entry is dropped
before anything else is imported (the console script has no such entry).
"""

import os
import sys

if not sys.flags.safe_path and sys.path and sys.path[0] in ("", os.getcwd()):
    del sys.path[0]

from softlab.cli.app import entry  # noqa: E402  (after the path is made safe)

if __name__ == "__main__":
    entry()
