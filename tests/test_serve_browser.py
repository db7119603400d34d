"""`sdflang serve` in a real browser (Debian's headless chromium through Selenium; the
helpers are tests/browser.py): the page loads and shows a frame, a slider and an orbit drag
change its pixels, a save of the scene updates it, a broken edit shows its diagnostic at its
line and the fix clears it; the server refuses files outside the scene's folder, foreign
Origin and Host headers. One server and one browser for the module (tiny frames)."""
from __future__ import annotations

import http.client
import json
import re

import pytest

import browser

SCENE = """\
// the browser tests' scene: small frames, params of every kind
param size = 0.7 in 0.3 .. 1.2;
param lift = 0 in -0.5 .. 0.5;
param tint = (0.9, 0.3, 0.2);
param gloss = 0.5;
camera(eye = (0, 1.5, 4.5), target = (0, 0, 0));
render(width = 160, height = 90, aa = 1, shadows = hard, ao = false);
background((0.55, 0.7, 0.9));
light(direction = (-0.5, -1, -0.4));
color(0.8, 0.8, 0.78) plane((0, 1, 0), -1);
translate(0, lift, 0) material(color = tint, specular = gloss, shininess = 30) sphere(size);
translate(1.6, -0.5, 0) color(0.3, 0.6, 0.3) box(0.5);
"""
BROKEN_LINE = 12  # the line of the typo below (1-based)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    top = tmp_path_factory.mktemp("serve")
    folder = top / "scenes"
    folder.mkdir()
    for name in ("secret.sdf", "secret.txt"):  # outside the scene's folder
        (top / name).write_text("// not yours\n", encoding="utf-8")
    (folder / "link.sdf").symlink_to(top / "secret.sdf")  # inside, leading outside
    scene = folder / "ball.sdf"
    scene.write_text(SCENE, encoding="utf-8")
    server = browser.Server(scene, cache_dir=str(top / "cache"), wait=False)  # a browser starts meanwhile
    yield server, scene
    status = server.stop()
    assert "Traceback" not in server.output, server.output
    assert status == 0, f"serve ended with status {status} on Ctrl-C:\n{server.output}"


@pytest.fixture(scope="module")
def page(served):
    missing = browser.browser_missing()
    if missing:  # the server's refusals are tested all the same
        pytest.skip(missing)
    server, _ = served
    driver = browser.chrome(1280, 800)
    try:
        driver.get(server.url)
        browser.wait_ready(driver, timeout=60)
        yield driver
    finally:
        driver.quit()


# One test for the page and one for the server's refusals (pytest-xdist hands a module's
# tests to several workers: each would start its own browser and server); each step is a
# function below, in the order they run.
def test_the_page_in_chromium(served, page):
    _, scene = served
    _loads_with_a_frame_and_the_params(page)
    _slider_changes_the_picture(page)
    _orbit_drag_changes_the_picture(page)
    _copy_scene_gives_camera_and_params(page)
    _save_updates_the_picture(page, scene)
    _broken_edit_shows_the_diagnostic_and_the_fix_clears_it(page, scene)
    _page_fetch_outside_the_folder_is_refused(page)


def test_the_server_refuses_foreign_files_hosts_and_origins(served):
    server, _ = served
    _no_file_outside_the_scene_folder(server)
    _a_file_inside_the_folder_is_served(server)
    _foreign_host_and_origin_headers_are_refused(server)
    _websocket_refuses_a_foreign_origin(server)


def _full_frame(driver):
    """The current frame once it is a full one: (number, pixels)."""
    f, q = browser.frame_of(driver)
    if q != "full":
        f = browser.wait_frame(driver, f - 1, "full")
    n, _, px = browser.pixels(driver)
    return n, px


def _loads_with_a_frame_and_the_params(page):
    n, quality, px = browser.pixels(page)
    assert n >= 0 and quality == "full"
    assert px.shape[:2] == (90, 160)
    assert px[..., :3].std() > 5, "the frame is one flat colour"
    kinds = page.execute_script("""
      const out = {};
      for (const el of document.querySelectorAll('input[data-param]')) {
        const k = el.dataset.param + (el.dataset.component !== undefined ? '.' + el.dataset.component : '');
        out[k] = [el.type, el.min, el.max];
      }
      return out;""")
    assert kinds["size"] == ["range", "0.3", "1.2"]
    assert kinds["lift"][0] == "range"
    assert kinds["gloss"][0] == "number"  # unbounded: a number box
    assert {k for k in kinds if k.startswith("tint.")} == {"tint.0", "tint.1", "tint.2"}
    lines = page.execute_script(
        "return [...document.querySelectorAll('#source span.line')].map(s => s.dataset.line)")
    assert lines[:3] == ["1", "2", "3"] and len(lines) >= SCENE.count("\n")
    assert page.execute_script("return document.querySelectorAll('#diagnostics .diagnostic').length") == 0


def _slider_changes_the_picture(page):
    n0, before = _full_frame(page)
    browser.set_param(page, "size", 1.1)
    n1 = browser.wait_frame(page, n0, "full")
    _, _, after = browser.pixels(page)
    assert browser.differs(before, after), "the slider moved, the picture did not"
    stats = page.execute_script("return window.sdflangStats")
    assert stats["frames"] >= 1 and 0 < stats["lastLatencyMs"] < 30000, stats
    # a vector param's component too
    browser.set_param(page, "tint", 0.1, component=0)
    browser.wait_frame(page, n1, "full")
    _, _, tinted = browser.pixels(page)
    assert browser.differs(after, tinted)


def _orbit_drag_changes_the_picture(page):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    n0, before = _full_frame(page)
    view = page.find_element(By.ID, "view")
    (ActionChains(page).move_to_element(view).click_and_hold()
     .move_by_offset(25, 0).move_by_offset(25, 5).move_by_offset(20, 5).release().perform())
    browser.wait_frame(page, n0, "full")
    browser.until(page, lambda d: browser.frame_of(d)[1] == "full", 30, "the drag's full frame")
    _, _, after = browser.pixels(page)
    assert browser.differs(before, after), "the drag orbited nothing"


def _copy_scene_gives_camera_and_params(page):
    from selenium.webdriver.common.by import By

    page.find_element(By.ID, "copy-scene").click()
    text = browser.until(page, lambda d: d.find_element(By.ID, "scene-text").get_property("value"),
                         5, "textarea#scene-text")
    assert "camera(" in text
    m = re.search(r"param size = ([-\d.e]+)", text)
    assert m and abs(float(m.group(1)) - 1.1) < 1e-3, text  # the slider's step


def _save_updates_the_picture(page, scene):
    n0, before = _full_frame(page)
    browser.write_scene(scene, SCENE.replace("color(0.3, 0.6, 0.3) box(0.5)",
                                             "color(0.9, 0.9, 0.1) box(0.7)"))

    def changed(d):
        f, q = browser.frame_of(d)
        if f <= n0 or q != "full":
            return False
        return browser.differs(before, browser.pixels(d)[2])
    browser.until(page, changed, 30, "a new frame after the save")
    assert page.execute_script(
        "return document.getElementById('source').innerText").count("box(0.7)") == 1


def _broken_edit_shows_the_diagnostic_and_the_fix_clears_it(page, scene):
    lines = SCENE.splitlines(keepends=True)
    lines[BROKEN_LINE - 1] = "translate(1.6, -0.5, 0) color(0.3, 0.6, 0.3) bx(0.5);\n"
    browser.write_scene(scene, "".join(lines))
    diags = browser.until(page, lambda d: d.execute_script("""
        return [...document.querySelectorAll('#diagnostics .diagnostic')]
               .map(e => [e.dataset.line, e.innerText]);"""), 30, "#diagnostics .diagnostic")
    assert [line for line, _ in diags] == [str(BROKEN_LINE)], diags
    assert "bx" in diags[0][1] and "error" in diags[0][1], diags
    marked = page.execute_script(
        "return [...document.querySelectorAll('#source span.line.error')].map(s => s.dataset.line)")
    assert marked == [str(BROKEN_LINE)]
    # the last good picture stays
    _, quality, px = browser.pixels(page)
    assert px.shape[:2] == (90, 160)

    browser.write_scene(scene, SCENE)
    browser.until(page, lambda d: d.execute_script(
        "return document.querySelectorAll('#diagnostics .diagnostic').length === 0 &&"
        " document.querySelectorAll('#source span.line.error').length === 0"), 30,
        "the diagnostics cleared by the fix")


# ------------------------------------------------------------------ what the server refuses
def _get(server, path: str, headers: dict | None = None) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        conn.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
        conn.putheader("Host", (headers or {}).pop("Host", f"127.0.0.1:{server.port}"))
        for k, v in (headers or {}).items():
            conn.putheader(k, v)
        conn.endheaders()
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


OUTSIDE = [
    "/../secret.txt", "/../secret.sdf", "/static/../../secret.txt", "/%2e%2e/secret.sdf",
    "/static/%2e%2e/%2e%2e/secret.txt", "/static/..%2f..%2fsecret.txt", "/files/../secret.sdf",
    "/files/%2e%2e/secret.sdf", "/files/..%2fsecret.sdf", "/files/%2e%2e%2fsecret.sdf",
    "/files/link.sdf", "/files//etc/passwd", "/files/%2fetc%2fpasswd", "/files/..%5csecret.sdf",
    "/files/../../../../../../etc/passwd", "//etc/passwd", "/static//etc/passwd", "/etc/passwd"]
def _no_file_outside_the_scene_folder(server):
    for path in OUTSIDE:
        status, body = _get(server, path)
        assert status in (400, 403, 404), (path, status, body[:200])
        assert b"not yours" not in body and b"root:" not in body, path


def _a_file_inside_the_folder_is_served(server):
    status, body = _get(server, "/files/ball.sdf")
    assert status == 200 and b"param size" in body


def _page_fetch_outside_the_folder_is_refused(page):
    got = page.execute_async_script("""
      const done = arguments[arguments.length - 1];
      Promise.all(['/files/../secret.sdf', '/files/%2e%2e/secret.sdf', '/files/..%2fsecret.sdf',
                   '/files/link.sdf', '/static/..%2f..%2fsecret.txt']
        .map(p => fetch(p).then(r => r.text().then(t => [r.status, t]))))
        .then(done, e => done(String(e)));""")
    assert isinstance(got, list), got
    for status, text in got:
        assert status in (400, 403, 404) and "not yours" not in text, got


def _foreign_host_and_origin_headers_are_refused(server):
    for path in ("/", "/files/ball.sdf", "/static/app.js"):
        for headers in ({"Host": "evil.example"}, {"Host": f"evil.example:{server.port}"},
                        {"Origin": "http://evil.example"},
                        {"Origin": f"http://127.0.0.1:{server.port + 1}"}):
            status, body = _get(server, path, dict(headers))
            assert status in (400, 403, 421), (path, headers, status)
            assert b"param size" not in body, (path, headers)
    status, body = _get(server, "/", {"Origin": f"http://localhost:{server.port}"})
    assert status == 200 and b'id="view"' in body


def _websocket_refuses_a_foreign_origin(server):
    import asyncio

    import aiohttp

    ws_url = server.url.replace("http://", "ws://") + "ws"

    async def attempt(origin):
        async with aiohttp.ClientSession() as session:
            try:
                async with session.ws_connect(ws_url, origin=origin) as ws:
                    msg = await ws.receive(timeout=20)
                    return "open", msg
            except aiohttp.WSServerHandshakeError as e:
                return "refused", e.status

    for origin in ("http://evil.example", "http://127.0.0.1.evil.example:%d" % server.port,
                   "null", "http://localhost:1"):
        kind, detail = asyncio.run(attempt(origin))
        assert (kind, detail in (400, 403)) == ("refused", True), (origin, kind, detail)
    kind, msg = asyncio.run(attempt(f"http://127.0.0.1:{server.port}"))
    assert kind == "open" and json.loads(msg.data)["type"] == "scene", (kind, msg)
