"""The operator paces a real session: each trial reaches the participant's page only when the operator
says so (the prompt answered from a second terminal, `softlab control RUN answer ID show`, as the monitor
does), the page's connection events are recorded, and the page cannot answer for the operator."""

import time
from functools import partial
from pathlib import Path

import yaml

from cli_run import cli
from softlab.engine.control import serve
from softlab.engine.runner import start_run
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store

from tests.ch4 import loopback

from .pageclient import FakePage, rows

ROOT = Path(__file__).resolve().parents[2]


wait_for = partial(loopback.wait_for, cap=20.0)  # a page's round trip under load takes seconds


def protocol(tmp_path):
    data = yaml.safe_load((ROOT / "protocols" / "ch5_exp1_workspace.yaml").read_text())
    data["participants"] = {"kind": "human", "ids": ["P01"]}
    data["rig"] = {"format": 1, "name": "phone_page", "backend": "real", "devices": {"screen": {
        "plugin": "touchscreen", "options": {"port": 0, "announce": False, "screen_width_mm": 71.5, "url_file": str(tmp_path / "url")}}}}
    return load_protocol(tmp_path / "p.yaml", text=yaml.safe_dump(data, sort_keys=False))


def test_the_operator_shows_each_trial_from_a_second_terminal(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    handle = start_run(protocol(tmp_path), store=store, headless=False)  # an operator is there: prompts wait
    server = serve(handle)
    page = None
    try:
        url = wait_for(lambda: (tmp_path / "url").is_file() and (tmp_path / "url").read_text().strip())
        page = FakePage(url)
        assert page.handshake()["type"] == "wait"  # nothing to see before the operator shows the trial
        screen = handle.rig.devices["screen"]
        for n in range(2):
            pending = wait_for(lambda: [d for d in handle.pending() if d.get("kind") == "prompt"])
            (prompt,) = pending
            assert "participant's screen" in prompt["message"] and screen.shown is None
            assert f"(page: {url})" in prompt["message"]  # the monitor tells the operator where the page is
            # the page sends what only the operator may: refused, the prompt still waits
            page.send({"type": "answer", "id": prompt["data"]["id"], "value": "show"})
            assert page.expect("refused")
            assert [d["data"]["id"] for d in handle.pending()] == [prompt["data"]["id"]]
            code, out, err = cli(capsys, "control", handle.run_id, "answer", prompt["data"]["id"], "show",
                                 "--store", str(store))
            assert code == 0, err
            task = page.expect("task")
            assert task["kind"] == "word" and wait_for(lambda: screen.shown == task["trial"])
            t0 = time.time() * 1000.0
            page.send({"type": "batch", "trial": task["trial"], "seq": 1,
                       "samples": rows(5, t0) + [[t0 + 50, 110, 505, 0.5, 10, 10, 7, 2]]})
            page.expect("ack")
            page.send({"type": "done", "trial": task["trial"], "seq": 1})
            page.expect("wait")
        assert handle.wait(timeout=30) == "done"
    finally:
        if page is not None:
            page.close()
        if handle.state.value not in ("done", "stopped", "aborted", "failed"):
            handle.stop("test over")
            handle.wait(timeout=30)
        server.close()
    rs = read_store(store)
    df = rs.trials(handle.run_id)
    assert len(df) == 2 and (df["status"] == "done").all()
    kinds = [e["kind"] for e in rs.events(handle.run_id)]
    assert kinds.count("prompt") == 2 and "page-connected" in kinds
    answers = [e for e in rs.events(handle.run_id) if e["kind"] == "answer"]
    assert all(a["data"]["source"] == "operator" and "softlab control" in a["data"].get("origin", "") for a in answers)


async def test_the_monitor_shows_the_prompt_with_the_pages_address_and_its_answer_shows_the_trial(tmp_path):
    # the monitor itself (not a second terminal): the prompt is on screen, "1" shows the trial on the page
    import asyncio

    from softlab.tui.app import SoftlabApp
    from softlab.tui.screens import PromptScreen
    from softlab.tui.sources import LiveSource

    def screen_text(app) -> str:
        return "\n".join("".join(seg.text for seg in strip) for strip in app.screen._compositor.render_strips())

    handle = start_run(protocol(tmp_path), store=tmp_path / "s.sqlite", headless=False)
    page = None
    try:
        url = await asyncio.to_thread(wait_for, lambda: (tmp_path / "url").is_file()
                                      and (tmp_path / "url").read_text().strip())
        page = FakePage(url)
        assert (await asyncio.to_thread(page.handshake))["type"] == "wait"
        app = SoftlabApp(LiveSource(handle), participant_view=False)
        async with app.run_test(size=(120, 40)) as pilot:
            for n in range(2):
                for _ in range(400):
                    app.refresh_model()
                    await pilot.pause(0.02)
                    if isinstance(app.screen, PromptScreen):
                        break
                assert isinstance(app.screen, PromptScreen)
                text = screen_text(app)
                assert "participant's screen" in text and "show" in text
                assert url.split("//")[1].rstrip("/") in text.replace("\n", "")  # where the page is
                await pilot.press("1")
                task = await asyncio.to_thread(page.expect, "task")
                assert task["kind"] == "word"
                t0 = time.time() * 1000.0
                page.send({"type": "batch", "trial": task["trial"], "seq": 1,
                           "samples": rows(5, t0) + [[t0 + 50, 110, 505, 0.5, 10, 10, 7, 2]]})
                await asyncio.to_thread(page.expect, "ack")
                page.send({"type": "done", "trial": task["trial"], "seq": 1})
                await asyncio.to_thread(page.expect, "wait")
            assert await asyncio.to_thread(handle.wait, 30) == "done"
        assert [c[0] for c in app.sent].count("answer") == 2
    finally:
        if page is not None:
            page.close()
        if handle.state.value not in ("done", "stopped", "aborted", "failed"):
            handle.stop("test over")
            handle.wait(timeout=30)
