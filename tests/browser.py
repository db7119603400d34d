"""The preview page (`sdflang serve`) in a real browser: Debian's headless chromium driven by
Selenium 4 through Debian's chromedriver (never a driver or browser downloaded at run time:
the Service names the driver's path, so Selenium Manager has nothing to look for).

Used by tests/test_serve_browser.py and by bench/serve_latency.py, bench/serve_screenshot.py:
- `browser_missing()`: why no browser can run here (None when chromium and its driver exist);
- `chrome(width, height)`: a headless Chrome session whose page area is width x height;
- `Server(scene)`: `python -m sdflang serve SCENE --port 0` in a subprocess (CI=true, a private
  SDFLANG_CACHE_DIR unless given), its URL read from the `serving ... at URL` line of its
  stderr, stopped with SIGINT (then killed) by `.stop()`;
- page helpers that follow the page's DOM contract (docs/serve.md): `wait_ready`, `frame_of`,
  `pixels` (the displayed image's pixels through a canvas), `wait_frame`, `set_param`.
"""
from __future__ import annotations

import base64
import importlib.util
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = os.environ.get("SDFLANG_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("SDFLANG_CHROMEDRIVER", "/usr/bin/chromedriver")
SERVING = re.compile(r"serving .* at (http://[^\s/]+:(\d+)/)")


def browser_missing() -> str | None:
    """Why the browser tests cannot run here, or None when they can."""
    for path, package in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            return f"{path} not found (Debian's {package} package; .ci/run installs it)"
    if importlib.util.find_spec("selenium") is None:
        return "selenium is not installed (the test extra)"
    return None


def chrome(width: int = 1280, height: int = 800, hook_frames: bool = False):
    """A headless chromium session whose viewport (the page's area) is width x height.
    `hook_frames`: every page it loads records the server's frame messages in
    window.__sdfFrames ({id, quality, engine, width, height, ms, t}) by wrapping WebSocket
    before the page's scripts run (the benchmark's view of the server's side)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}", "--no-first-run", "--disable-extensions",
                "--disable-background-networking", "--hide-scrollbars", "--mute-audio"):
        opts.add_argument(arg)
    service = Service(executable_path=CHROMEDRIVER, log_output=subprocess.DEVNULL)
    driver = webdriver.Chrome(service=service, options=opts)
    # the window's size includes the browser's frame; the page's own area is what counts
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
        "width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
    if hook_frames:
        driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": FRAME_HOOK})
    return driver


FRAME_HOOK = r"""
(() => {
  const Orig = window.WebSocket;
  window.__sdfFrames = [];
  function Hooked(url, protocols) {
    const ws = protocols === undefined ? new Orig(url) : new Orig(url, protocols);
    ws.addEventListener('message', (ev) => {
      if (typeof ev.data !== 'string') return;
      try {
        const m = JSON.parse(ev.data);
        if (m.type === 'frame') { m.t = performance.now(); window.__sdfFrames.push(m); }
      } catch (e) { /* not JSON: the page's business */ }
    });
    return ws;
  }
  Hooked.prototype = Orig.prototype;
  for (const k of ['CONNECTING', 'OPEN', 'CLOSING', 'CLOSED']) Hooked[k] = Orig[k];
  window.WebSocket = Hooked;
})();
"""


class Server:
    """`python -m sdflang serve SCENE --port 0 [args]` in a subprocess. `.url` and `.port`
    wait for its `serving ... at URL` line (RuntimeError with its output if it exits or prints
    none within `timeout` s); `wait=False` returns at once (start a browser meanwhile)."""

    def __init__(self, scene, args=(), cache_dir: str | None = None, timeout: float = 60,
                 env: dict | None = None, wait: bool = True):
        self._own_cache = cache_dir is None
        self.cache_dir = cache_dir or tempfile.mkdtemp(prefix="sdflang-serve-cache-")
        full_env = dict(os.environ, CI="true", SDFLANG_CACHE_DIR=self.cache_dir,
                        PYTHONPATH=os.pathsep.join(
                            [str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
        full_env.update(env or {})
        self.cmd = [sys.executable, "-m", "sdflang", "serve", str(scene), "--port", "0", *args]
        self.proc = subprocess.Popen(self.cmd, env=full_env, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     encoding="utf-8", errors="replace")
        self.stderr_lines: list[str] = []
        self.stdout_lines: list[str] = []
        self._url_found = threading.Event()
        self._url: str | None = None
        self._port: int | None = None
        self.timeout = timeout
        self._started = time.monotonic()
        threading.Thread(target=self._read, args=(self.proc.stderr, self.stderr_lines, True),
                         daemon=True).start()
        threading.Thread(target=self._read, args=(self.proc.stdout, self.stdout_lines, True),
                         daemon=True).start()
        if wait:
            self.wait_url()

    def wait_url(self) -> str:
        deadline = self._started + self.timeout
        while not self._url_found.wait(0.05):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                time.sleep(0.2)  # the rest of its output
                why = ("exited with status %s" % self.proc.returncode
                       if self.proc.poll() is not None else f"printed no URL in {self.timeout} s")
                self.stop()
                raise RuntimeError(f"{' '.join(self.cmd)} {why}:\n{self.output}")
        return self._url

    @property
    def url(self) -> str:
        return self.wait_url()

    @property
    def port(self) -> int:
        self.wait_url()
        return self._port

    def _read(self, stream, lines, look):
        for line in stream:
            lines.append(line)
            m = SERVING.search(line) if look and self._url is None else None
            if m:
                self._url, self._port = m.group(1), int(m.group(2))
                self._url_found.set()

    @property
    def output(self) -> str:
        return "".join(self.stdout_lines) + "".join(self.stderr_lines)

    def stop(self, timeout: float = 10) -> int | None:
        """Ctrl-C (SIGINT), then a kill after `timeout` s; the exit status (None: killed)."""
        status = self.proc.poll()
        if status is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                status = self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                status = None
        if self._own_cache:
            shutil.rmtree(self.cache_dir, ignore_errors=True)
        return status

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


# ---------------------------------------------------------------------- the page (DOM contract)
def until(driver, predicate, timeout: float, what: str):
    """predicate(driver)'s first true value within `timeout` s (polled), else AssertionError
    with `what` and the page's state."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate(driver)
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}; page: "
                                 f"{page_state(driver)}")
        time.sleep(0.03)


def page_state(driver) -> dict:
    return driver.execute_script("""
      const img = document.getElementById('view');
      const d = document.getElementById('diagnostics');
      return {state: document.body && document.body.dataset.state,
              frame: img && img.dataset.frame, quality: img && img.dataset.quality,
              diagnostics: d && d.innerText.slice(0, 400),
              stats: window.sdflangStats || null};""")


def frame_of(driver) -> tuple[int, str | None]:
    """(data-frame, data-quality) of img#view; (-1, None) before the first frame."""
    f, q = driver.execute_script(
        "const i = document.getElementById('view');"
        "return i ? [i.dataset.frame ?? null, i.dataset.quality ?? null] : [null, null];")
    return (int(f) if f not in (None, "") else -1), q


def wait_ready(driver, timeout: float = 60) -> int:
    """Wait for body[data-state=ready] and a displayed frame; its data-frame."""
    until(driver, lambda d: d.execute_script(
        "return document.body && document.body.dataset.state === 'ready'"), timeout,
        "body[data-state=ready]")
    return until(driver, lambda d: frame_of(d)[0] >= 0 and frame_of(d)[0] + 1, timeout,
                 "img#view[data-frame]") - 1


def wait_frame(driver, after: int, quality: str | None = "full", timeout: float = 30) -> int:
    """Wait for a frame numbered above `after` (of that quality); its number."""
    def newer(d):
        f, q = frame_of(d)
        return f > after and (quality is None or q == quality) and f + 1
    return until(driver, newer, timeout, f"a {quality or 'new'} frame after #{after}") - 1


PIXELS_JS = """
  const done = arguments[arguments.length - 1];
  const img = document.getElementById('view');
  if (!img || !img.getAttribute('src')) { done(null); return; }
  // the attributes and the src change together; the src may still be decoding
  const frame = img.dataset.frame ?? null, quality = img.dataset.quality ?? null;
  const draw = () => {
    const c = document.createElement('canvas');
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    c.getContext('2d').drawImage(img, 0, 0);
    done([frame, quality, c.toDataURL('image/png')]);
  };
  if (img.complete && img.naturalWidth) draw(); else img.decode().then(draw, () => done(null));
"""


def pixels(driver):
    """(frame number, quality, the displayed image's RGBA pixels as a uint8 numpy array), read
    through a canvas in the page (what the page shows, not a second request)."""
    import numpy as np
    from PIL import Image

    got = driver.execute_async_script(PIXELS_JS)
    if got is None:
        raise AssertionError(f"img#view shows no image; page: {page_state(driver)}")
    frame, quality, url = got
    data = base64.b64decode(url.split(",", 1)[1])
    rgba = np.asarray(Image.open(io.BytesIO(data)).convert("RGBA"))
    return (int(frame) if frame not in (None, "") else -1), quality, rgba


def differs(a, b, min_fraction: float = 0.002) -> bool:
    """Whether two images differ in more than `min_fraction` of their pixels (or in shape)."""
    import numpy as np

    if a.shape != b.shape:
        return True
    changed = np.any(np.abs(a.astype(int) - b.astype(int)) > 2, axis=-1)
    return changed.mean() > min_fraction


SET_PARAM_JS = """
  const [name, value, component] = arguments;
  let sel = 'input[data-param="' + name + '"]';
  if (component !== null) sel += '[data-component="' + component + '"]';
  const el = document.querySelector(sel);
  if (!el) return 'no element ' + sel;
  el.value = String(value);
  window.__sdfInputAt = performance.now();
  el.dispatchEvent(new Event('input', {bubbles: true}));
  return null;
"""


def set_param(driver, name: str, value: float, component: int | None = None) -> None:
    """Set a param's input (slider or number box; a vector's `component`) and fire `input`."""
    err = driver.execute_script(SET_PARAM_JS, name, value, component)
    if err:
        raise AssertionError(f"{err}; page: {page_state(driver)}")


def write_scene(path: Path, text: str) -> None:
    """Save a scene file the way an editor does (whole at once, a new mtime)."""
    tmp = path.with_name(path.name + ".tmp~")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
