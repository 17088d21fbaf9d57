"""The emergency-stop banner: always on screen, red, names its keys; clicking it stops the rig too."""

from __future__ import annotations

from textual.widgets import Static


class EStopBanner(Static):
    DEFAULT_CSS = """
    EStopBanner { width: auto; padding: 0 1; background: $error; color: $text; text-style: bold; }
    EStopBanner.-fired { background: $error-darken-2; text-style: bold reverse; }
    """

    def __init__(self, **kwargs):
        super().__init__("■ E-STOP  ! / F12", **kwargs)

    def fired(self) -> None:
        self.add_class("-fired")
        self.update("■ E-STOPPED")

    def on_click(self) -> None:
        self.app.run_action("emergency_stop")
