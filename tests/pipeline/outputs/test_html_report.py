"""report.html in a real browser: Debian's Chromium, headless, driven by Playwright (``.ci/run`` installs
Chromium when it is missing). The page must load with no console error, every image must decode, and the
video must report the executed run's duration and play."""
import json
import shutil
from pathlib import Path

import pytest

from pipeline.cli import run_task

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: as the machine's own browser tests start it: no sandbox (root), no network beyond the page's files
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--autoplay-policy=no-user-gesture-required"]


def inspect_page(html: Path, screenshot: Path | None = None) -> dict:
    """Open ``html`` from the file system in headless Chromium; return the console errors, each image's
    natural width, the video's duration and its currentTime after a second of playing."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(Path(html).resolve().as_uri(), wait_until="load")
            widths = page.eval_on_selector_all("img", "els => els.map(e => e.complete ? e.naturalWidth : 0)")
            out = {"errors": errors, "image_widths": widths, "duration_s": None, "played_s": None}
            if page.query_selector("video") is not None:
                out["duration_s"] = page.evaluate(
                    "() => new Promise((ok, fail) => { const v = document.querySelector('video');"
                    " if (v.readyState >= 1) ok(v.duration);"
                    " v.addEventListener('loadedmetadata', () => ok(v.duration));"
                    " v.addEventListener('error', () => fail('video error ' + (v.error && v.error.code))); })")
                page.evaluate("() => document.querySelector('video').play()")
                page.wait_for_timeout(1200)
                out["played_s"] = page.evaluate("() => document.querySelector('video').currentTime")
                page.evaluate("() => { const v = document.querySelector('video'); v.pause(); v.currentTime = 0; }")
            if screenshot is not None:
                page.screenshot(path=str(screenshot), full_page=True)
            return out
        finally:
            browser.close()


def _run(task, out, *extra, capsys):
    try:
        code = run_task.main([task, "--out", str(out), *extra])
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads((out / "report.json").read_text())


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs Debian's chromium)")
def test_the_run_page_plays_its_video_in_chromium(tmp_path, capsys):
    rep = _run("retrieve_cup", tmp_path / "run", capsys=capsys)
    html = tmp_path / "run" / "report.html"
    assert rep["artefacts"]["page"] == str(html) and rep["execution"]["video_codec"] == "h264"
    got = inspect_page(html, tmp_path / "page.png")
    assert got["errors"] == []
    assert len(got["image_widths"]) == 3 and all(w > 0 for w in got["image_widths"])  # keyframes, Fig. 5a, TSRs
    m = rep["execution"]["metrics"]
    # the video shows the whole executed run: the trajectory, then the object settling at the goal
    assert abs(got["duration_s"] - m["simulated_s"]) <= 0.05 * m["simulated_s"], (got, m["simulated_s"])
    assert got["duration_s"] >= m["trajectory_s"]
    assert got["played_s"] > 0.3
    assert (tmp_path / "page.png").stat().st_size > 20_000
    text = html.read_text()
    for word in ("retrieve_cup", "pr2", "guiding TSR", "Pose constraint", "Stage timings", "report.json",
                 "What each bound of the pose constraint comes from", "pose constraint held",
                 "motion / demonstration", "path / demonstration"):
        assert word in text
    # the cup's tilt bounds: the shelf stops a tilt in the passage, nothing stops it outside
    assert text.count("the geometry in the passage; habit outside it") == 2, text


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs Debian's chromium)")
def test_a_run_without_video_still_has_its_page(tmp_path, capsys):
    rep = _run("remove_nut", tmp_path / "run", "--no-video", capsys=capsys)
    html = tmp_path / "run" / "report.html"
    got = inspect_page(html)
    assert got["errors"] == [] and got["duration_s"] is None and "<video" not in html.read_text()
    assert len(got["image_widths"]) == 2 and all(w > 0 for w in got["image_widths"])
    assert rep["success"]
