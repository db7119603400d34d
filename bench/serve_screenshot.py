"""The README's picture of the preview page: `sdflang serve examples/params.sdf` in Debian's
headless chromium (tests/browser.py), a page area of 1280x800, a slider moved and the camera
orbited a little so that the page shows what it is for; saved as docs/serve.png.

    python bench/serve_screenshot.py [SCENE] [-o docs/serve.png]

The PNG is reduced to 256 colours when the full-colour one is over 300 KB (the repository's
budget for it).
"""
from __future__ import annotations

import argparse
import io
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))

import browser  # noqa: E402  (tests/browser.py)

LIMIT = 300_000


def shoot(scene: Path, out: Path, width: int = 1280, height: int = 800) -> int:
    from PIL import Image
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    with tempfile.TemporaryDirectory(prefix="sdflang-shot-") as cache, \
            browser.Server(scene, cache_dir=cache) as server:
        driver = browser.chrome(width, height)
        try:
            driver.get(server.url)
            n = browser.wait_ready(driver, timeout=120)
            if driver.execute_script("return !!document.querySelector('input[data-param=\"twist\"]')"):
                browser.set_param(driver, "twist", 54)  # on the slider's step
                n = browser.wait_frame(driver, n, "full", timeout=60)
            view = driver.find_element(By.ID, "view")
            (ActionChains(driver).move_to_element(view).click_and_hold()
             .move_by_offset(-30, 0).move_by_offset(-30, 4).release().perform())
            n = browser.wait_frame(driver, n, "full", timeout=60)
            time.sleep(0.5)  # let the page settle (no preview left on screen)
            browser.until(driver, lambda d: browser.frame_of(d)[1] == "full", 30, "a full frame")
            png = driver.get_screenshot_as_png()
        finally:
            driver.quit()
    img = Image.open(io.BytesIO(png)).convert("RGB")
    buf = io.BytesIO()
    img.save(buf, "PNG", optimize=True)
    if buf.tell() > LIMIT:
        buf = io.BytesIO()
        img.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
            buf, "PNG", optimize=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(buf.getvalue())
    print(f"{out}: {img.width}x{img.height}, {buf.tell() // 1024} KB")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", type=Path, default=ROOT / "examples" / "params.sdf")
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "serve.png")
    args = ap.parse_args(argv)
    missing = browser.browser_missing()
    if missing:
        print(f"serve_screenshot: {missing}", file=sys.stderr)
        return 2
    return shoot(args.scene, args.output)


if __name__ == "__main__":
    sys.exit(main())
