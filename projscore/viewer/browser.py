"""Drive the viewer in a headless Chromium (playwright): wait for the scene, click the floor, screenshot.

The browser tests and the README screenshots use these same functions.
Chromium comes from the system's packages (``/usr/bin/chromium``) and renders
WebGL in software (SwiftShader).  ``python -m projscore.viewer.browser --run RUN
--scene DATASET/SCENE --out FILE.png [--near X,Y]`` serves a scene in-process
and writes a screenshot.
"""

from __future__ import annotations

import contextlib
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import ProjscoreError

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ("--use-angle=swiftshader", "--enable-unsafe-swiftshader")
VIEWPORT = (1280, 800)
"""Width and height of the page for screenshots, pixels (tests use a smaller one: software rendering)."""
_HIDE_NOTIFICATIONS = ".mantine-Notifications-root { display: none !important; }"


class BrowserUnavailable(ProjscoreError):
    """Chromium (or playwright) cannot start on this machine."""


@dataclass
class Page:
    """An open viewer page and the console errors it logged."""

    page: object
    errors: list[str] = field(default_factory=list)


def probe(timeout_s: float = 30.0) -> None:
    """Start and stop Chromium once; :class:`BrowserUnavailable` (with the reason) if it cannot start."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as err:
        raise BrowserUnavailable(f"playwright is not installed ({err})") from None
    if not Path(CHROMIUM).is_file():
        raise BrowserUnavailable(f"{CHROMIUM} not found (apt package chromium)")
    with sync_playwright() as pw:
        try:
            browser = pw.chromium.launch(
                executable_path=CHROMIUM, headless=True, args=list(CHROMIUM_ARGS), timeout=timeout_s * 1000
            )
        except Exception as err:  # playwright raises its own Error type for every launch failure
            raise BrowserUnavailable(f"{CHROMIUM} does not start: {str(err).splitlines()[0]}") from None
        browser.close()


@contextlib.contextmanager
def open_page(url: str, timeout_s: float = 60.0, viewport: tuple[int, int] = VIEWPORT) -> Iterator[Page]:
    """A headless Chromium page on ``url`` once the viewer's scene is drawn (canvas not blank)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as err:
        raise BrowserUnavailable(f"playwright is not installed ({err})") from None
    if not Path(CHROMIUM).is_file():
        raise BrowserUnavailable(f"{CHROMIUM} not found (apt package chromium)")
    with sync_playwright() as pw:
        try:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=list(CHROMIUM_ARGS))
        except Exception as err:  # playwright raises its own Error type for every launch failure
            raise BrowserUnavailable(f"{CHROMIUM} does not start: {str(err).splitlines()[0]}") from None
        try:
            page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
            out = Page(page)
            page.on("console", lambda m: out.errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: out.errors.append(str(e)))
            page.set_default_timeout(timeout_s * 1000)
            page.goto(url)
            page.add_style_tag(content=_HIDE_NOTIFICATIONS)
            page.wait_for_selector("canvas")
            page.get_by_text("Best pose (grid)").wait_for()
            wait_for_render(out, timeout_s)
            yield out
        finally:
            browser.close()


def screenshot(page: Page, path: str | Path | None = None) -> np.ndarray:
    """(H, W, 3) uint8 RGB of the page (written to ``path`` as PNG when given)."""
    png = page.page.screenshot(path=None if path is None else str(path))
    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    return bgr[..., ::-1]


def canvas_screenshot(page: Page) -> np.ndarray:
    """(H, W, 3) uint8 RGB of the 3D canvas alone (without the GUI panel)."""
    png = page.page.locator("canvas").first.screenshot()
    return cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]


def wait_for_render(page: Page, timeout_s: float = 60.0) -> None:
    """Until the canvas shows more than its background colour."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        img = canvas_screenshot(page)
        if distinct_colours(img) > 50:
            return
        time.sleep(0.5)
    raise ProjscoreError(f"the viewer's canvas stayed blank for {timeout_s:.0f} s")


def distinct_colours(image: np.ndarray) -> int:
    """Number of distinct RGB colours of an image."""
    flat = image.reshape(-1, 3).astype(np.int64)
    return int(np.unique((flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]).size)


def press(page: Page, label: str, settle_s: float = 1.0) -> None:
    """Click the GUI button with that label and let the scene redraw."""
    page.page.get_by_role("button", name=label).click()
    time.sleep(settle_s)


def toggle(page: Page, label: str, settle_s: float = 1.0) -> None:
    """Click the GUI checkbox with that label and let the scene redraw."""
    page.page.get_by_role("checkbox", name=label).click()
    time.sleep(settle_s)


def click_floor(page: Page, camera, xy: tuple[float, float], floor_z: float) -> tuple[float, float]:
    """Click the canvas where ``camera`` (a :class:`~projscore.viewer.app.CameraView` already set) sees
    the floor point ``xy``; return the pixel clicked."""
    box = page.page.locator("canvas").first.bounding_box()
    u, v = camera.pixel_of(np.array([xy[0], xy[1], floor_z]), box["width"], box["height"])
    x, y = box["x"] + u, box["y"] + v
    tag = page.page.evaluate("([x, y]) => document.elementFromPoint(x, y)?.tagName ?? ''", [x, y])
    if tag.lower() != "canvas":
        raise ProjscoreError(
            f"floor point {xy} is not on the open canvas at pixel ({u:.0f}, {v:.0f}): {tag!r}"
        )
    page.page.mouse.click(x, y)
    return u, v


_POSE = re.compile(
    r"Query near \((?P<nx>-?[\d.]+), (?P<ny>-?[\d.]+)\) m, radius (?P<r>[\d.]+) m.*?"
    r"Best pose (?P<method>\w+): x (?P<x>-?[\d.]+) m, y (?P<y>-?[\d.]+) m, yaw (?P<yaw>-?[\d.]+) deg, "
    r"score (?P<score>-?[\d.]+) m\^?2, wall (?P<wall>-?\d+)",
    re.S,
)


def shown_pose(page: Page, timeout_s: float = 30.0, after: str = "") -> dict[str, float | str]:
    """The query and pose the GUI shows (waits until one is shown and differs from ``after``)."""
    deadline, text = time.monotonic() + timeout_s, ""
    while time.monotonic() < deadline:
        text = page.page.inner_text("body")
        m = _POSE.search(text)
        if m and m.group(0) != after:
            out: dict[str, float | str] = {k: float(v) for k, v in m.groupdict().items() if k != "method"}
            out["method"], out["text"] = m.group("method"), m.group(0)
            return out
        time.sleep(0.25)
    query = text[text.find("Query near") :][:200] if "Query near" in text else "no query"
    raise ProjscoreError(f"no pose shown in the viewer's GUI within {timeout_s:.0f} s ({query!r})")


def capture(
    url: str,
    out_png: str | Path,
    content,
    near_xy: tuple[float, float] | None = None,
    view: str = "Oblique view",
) -> dict:
    """Screenshot the viewer at ``url`` from ``view`` (a camera button), after a floor click at ``near_xy``.

    Returns ``{"seconds_to_render": s, "pose": {...} or None}``.
    """
    from .app import top_view

    t0 = time.perf_counter()
    with open_page(url) as page:
        seconds = time.perf_counter() - t0
        pose = None
        if near_xy is not None:
            press(page, "Top view")
            click_floor(page, top_view(content), near_xy, content.floor_z)
            pose = shown_pose(page)
        press(page, view)
        screenshot(page, out_png)
    return {"seconds_to_render": seconds, "pose": pose}


def main(argv: list[str] | None = None) -> None:
    import argparse

    from ..config import load_config
    from ..io.scene_folder import run_file
    from .app import SceneViewer, start_server
    from .content import load_scene_content, scene_folder_of

    parser = argparse.ArgumentParser(prog="python -m projscore.viewer.browser", description=__doc__)
    parser.add_argument("--run", required=True)
    parser.add_argument("--scene", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--near", default=None, help="X,Y floor point to click before the screenshot")
    parser.add_argument(
        "--view", default="Oblique view", choices=["Oblique view", "Top view", "Behind the robot"]
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    config_path = run_file(args.run, "config")
    content = load_scene_content(
        scene_folder_of(args.run, args.scene), load_config(config_path if config_path.is_file() else None)
    )
    server = start_server("127.0.0.1", 0)
    try:
        SceneViewer(server, content)
        loaded = time.perf_counter() - t0
        near = tuple(float(v) for v in args.near.split(",")) if args.near else None
        info = capture(f"http://127.0.0.1:{server.get_port()}", args.out, content, near, args.view)
    finally:
        server.stop()
    print(
        f"{content.key}: scene loaded in {loaded:.2f} s, drawn in the browser after "
        f"{info['seconds_to_render']:.2f} s; wrote {args.out}"
        + (f"; {info['pose']['text']}" if info["pose"] else "")
    )


if __name__ == "__main__":
    main()
