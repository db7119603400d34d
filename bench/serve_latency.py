"""The preview page's latency: a slider change to the display of its new full frame, measured
end to end in a real browser (Debian's headless chromium through Selenium; tests/browser.py).

    python bench/serve_latency.py [SCENE] [--moves 30] [--param NAME] [--size 640x360]

Starts `sdflang serve SCENE` (a fresh cache: the first frames are on the tape while the compiled
program builds), opens the page, moves the slider until the frames come from the compiled engine
(warm), then moves it --moves times, one at a time, each time waiting for its full frame, and
prints the median and p90 of the page's own window.sdflangStats.lastLatencyMs (from the input
event to the display of the full frame), of the same interval seen from outside the page's code
(a MutationObserver on img#view), and of the server's render time (the frame messages' `ms`).
SCENE defaults to the benchmark's scene A (../shared/bench/scenes/a.sdf beside the checkout)
when present, else examples/params.sdf; a scene without a ranged param gets one (an extra
light's intensity: the same shapes, one more light) in a copy, since a slider needs a param.
Target: <= 100 ms (median) at 640x360.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

import browser  # noqa: E402  (tests/browser.py)

SCENE_A = ROOT.parent / "shared" / "bench" / "scenes" / "a.sdf"
PARAMS = ROOT / "examples" / "params.sdf"

MOVE_JS = """
  const [name, value, timeoutMs] = arguments;
  const done = arguments[arguments.length - 1];
  const img = document.getElementById('view');
  const el = document.querySelector('input[type="range"][data-param="' + name + '"]');
  if (!el) { done({error: 'no slider for ' + name}); return; }
  const n0 = +img.dataset.frame;
  const frames0 = (window.__sdfFrames || []).length;
  let ob = null, timer = null, t0 = 0;
  const finish = (r) => { ob.disconnect(); clearTimeout(timer); done(r); };
  ob = new MutationObserver(() => {
    if (+img.dataset.frame > n0 && img.dataset.quality === 'full') {
      const seen = performance.now() - t0;
      finish({seen: seen, t0: t0, frame: +img.dataset.frame,
              server: (window.__sdfFrames || []).slice(frames0)});
    }
  });
  ob.observe(img, {attributes: true});
  timer = setTimeout(() => finish({error: 'no full frame in ' + timeoutMs + ' ms'}), timeoutMs);
  el.value = String(value);
  t0 = performance.now();
  el.dispatchEvent(new Event('input', {bubbles: true}));
"""


def with_param(text: str) -> tuple[str, str]:
    """A copy of a scene with no ranged param that has one: an extra light's intensity."""
    name = "bench_light"
    return (f"param {name} = 0.3 in 0 .. 0.6;\n" + text
            + f"\nlight(direction = (0.4, -1, 0.6), intensity = {name});\n"), name


def sized(text: str, width: int, height: int) -> str:
    """The scene's text with its render(...) statement given width and height."""
    m = re.search(r"^render\((.*?)\);", text, re.M | re.S)
    if not m:
        return text + f"\nrender(width = {width}, height = {height});\n"
    inner = re.sub(r"\b(width|height)\s*=\s*[^,)]+,?\s*", "", m.group(1)).strip().rstrip(",")
    keep = (", " + inner) if inner else ""
    return text[:m.start()] + f"render(width = {width}, height = {height}{keep});" + text[m.end():]


def serve_help() -> str:
    out = subprocess.run([sys.executable, "-m", "sdflang", "serve", "--help"], cwd=ROOT,
                         capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return out.stdout


def shown_path(path: Path) -> str:
    """A scene's path for the figures: relative to the checkout, else its name only."""
    p = path.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else p.name


def summary(values):
    return {"median": round(statistics.median(values), 2),
            "p90": round(percentile(values, 0.9), 2)} if values else None


def percentile(values, p):
    s = sorted(values)
    k = (len(s) - 1) * p
    lo, hi = int(k), min(int(k) + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", type=Path,
                    default=SCENE_A if SCENE_A.exists() else PARAMS)
    ap.add_argument("--moves", type=int, default=30)
    ap.add_argument("--param", help="the slider to move (default: the scene's first ranged param)")
    ap.add_argument("--size", default="640x360", help="the frame's WIDTHxHEIGHT")
    ap.add_argument("--warm-timeout", type=float, default=180)
    ap.add_argument("--serve-arg", action="append", default=[],
                    help="one more argument for sdflang serve (repeatable)")
    ap.add_argument("--json", type=Path, help="write the figures there too")
    args = ap.parse_args(argv)
    missing = browser.browser_missing()
    if missing:
        print(f"serve_latency: {missing}", file=sys.stderr)
        return 2
    width, height = (int(v) for v in args.size.lower().split("x"))

    import sdflang

    work = Path(tempfile.mkdtemp(prefix="sdflang-serve-bench-"))
    text = args.scene.read_text(encoding="utf-8")
    scene = sdflang.load(args.scene)
    ranged = [n for n, p in scene.params.items() if p.lo is not None and len(p.default) == 1]
    name = args.param or (ranged[0] if ranged else None)
    added = None
    if name is None:
        text, name = with_param(text)
        added = name
    serve_args = list(args.serve_arg)
    if "--width" in serve_help():
        serve_args += ["--width", str(width), "--height", str(height)]
    else:  # the frame size in the copy's own render(...) settings
        text = sized(text, width, height)
    copy = work / args.scene.name
    copy.write_text(text, encoding="utf-8")
    for imp in re.findall(r'import\s+"([^"]+)"', text):  # its imports beside it
        src = args.scene.parent / imp
        if src.exists():
            (work / imp).parent.mkdir(parents=True, exist_ok=True)
            (work / imp).write_text(src.read_text(encoding="utf-8"), encoding="utf-8")
    info = sdflang.load(copy).params[name]
    lo, hi = info.lo[0], info.hi[0]

    load0 = [round(x, 2) for x in os.getloadavg()]
    t_start = time.perf_counter()
    with browser.Server(copy, serve_args, cache_dir=str(work / "cache")) as server:
        driver = browser.chrome(1280, 800, hook_frames=True)
        try:
            driver.set_script_timeout(120)
            driver.get(server.url)
            browser.wait_ready(driver, timeout=120)
            t_ready = time.perf_counter() - t_start

            def move(i):
                frac = 0.15 + 0.7 * ((i * 7) % 11) / 10
                got = driver.execute_async_script(MOVE_JS, name, lo + (hi - lo) * frac, 60000)
                if "error" in got:
                    raise SystemExit(f"serve_latency: {got['error']}; page: "
                                     f"{browser.page_state(driver)}\n{server.output}")
                full = [m for m in got["server"] if m.get("quality") == "full"]
                preview = [m for m in got["server"] if m.get("quality") == "preview"]
                got["full"] = full[-1] if full else None
                got["preview"] = preview[-1] if preview else None
                time.sleep(0.05)  # the page's own figure, set beside the frame's display
                got["stats"] = driver.execute_script("return window.sdflangStats")
                return got

            # warm: until the full frames come from the compiled engine (then two more)
            i, deadline, warm = 0, time.monotonic() + args.warm_timeout, 0
            while warm < 3:
                got = move(i)
                i += 1
                engine = (got["full"] or {}).get("engine")
                warm = warm + 1 if engine == "compiled" else 0
                if time.monotonic() > deadline:
                    print(f"serve_latency: still on {engine} after {args.warm_timeout} s; "
                          "measuring that", file=sys.stderr)
                    break
            t_warm = time.perf_counter() - t_start
            rows = [move(i + k) for k in range(args.moves)]
        finally:
            driver.quit()

    page = [r["stats"]["lastLatencyMs"] for r in rows]
    seen = [r["seen"] for r in rows]
    ms = [r["full"]["ms"] for r in rows if r["full"] and r["full"].get("ms") is not None]
    arrived = [r["full"]["t"] - r["t0"] for r in rows if r["full"]]
    shown = [r["seen"] - (r["full"]["t"] - r["t0"]) for r in rows if r["full"]]
    pms = [r["preview"]["ms"] for r in rows if r["preview"]]
    engines = sorted({(r["full"] or {}).get("engine") or "?" for r in rows})
    sizes = sorted({f"{r['full']['width']}x{r['full']['height']}" for r in rows if r["full"]})
    figures = {
        "scene": shown_path(args.scene), "param": name, "added_param": added, "moves": len(rows),
        "size": sizes, "engines": engines, "ready_s": round(t_ready, 2), "warm_s": round(t_warm, 2),
        "page_latency_ms": summary(page), "observed_latency_ms": summary(seen),
        "server_render_ms": summary(ms), "server_preview_ms": summary(pms),
        "full_message_arrived_ms": summary(arrived), "arrived_to_shown_ms": summary(shown),
        "loadavg_before": load0, "loadavg_after": [round(x, 2) for x in os.getloadavg()],
        "cpus": os.cpu_count(),
    }
    label = args.scene.name + (f" (+ param {added})" if added else "")
    print(f"scene {label}, slider {name}, {len(rows)} moves, frames {', '.join(sizes)} on "
          f"{', '.join(engines)}; first full frame after {t_ready:.1f} s, warm after {t_warm:.1f} s")
    print(f"{'':40} {'median':>8} {'p90':>8}")
    for title, key in (("input -> full frame shown (sdflangStats)", "page_latency_ms"),
                       ("input -> full frame shown (observer)", "observed_latency_ms"),
                       ("server: full frame (render + PNG)", "server_render_ms"),
                       ("server: its preview first", "server_preview_ms"),
                       ("input -> full frame's message arrived", "full_message_arrived_ms"),
                       ("arrived -> shown (PNG decode)", "arrived_to_shown_ms")):
        f = figures[key]
        if f:
            print(f"{title:40} {f['median']:6.1f} ms {f['p90']:6.1f} ms")
    verdict = figures["page_latency_ms"]["median"] <= 100
    print(f"target <= 100 ms: {'met' if verdict else 'NOT met'}; load average "
          f"{figures['loadavg_before'][0]} before, {figures['loadavg_after'][0]} after "
          f"on {figures['cpus']} CPUs")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
