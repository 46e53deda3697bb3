#!/usr/bin/env python3
"""Opens a recording in the Rerun web viewer in headless Chromium, saves screenshots and
measures how responsive the viewer is.

    tools/viewer_shots.py RECORDING.rrd --out DIR [--prefix NAME] [--seek 1.475 | --seek-step N]
                          [--switch-timeline] [--playback 10]

Set-up (verified on a 2-core machine with software rendering):
* Debian `chromium` (`apt-get install chromium`); PyPI `playwright` in any virtual environment
  (`pip install playwright`, never `playwright install`: the script drives /usr/bin/chromium);
* the Rerun CLI of the rerun-sdk 0.36.3 wheel (`--rerun`, default: `rerun` on PATH), started as
  `rerun --web-viewer --serve-web --bind 127.0.0.1 FILE`;
* the viewer URL with `&renderer=webgl` (WebGPU crashes on SwiftShader).

What it measures, from a requestAnimationFrame probe injected before the viewer starts (the
viewer is a single-threaded wasm app: while it ingests data or draws a heavy frame, the page's
frames stall, so the probe's frame gaps are the viewer's frame times):
* `load_s`: from navigation to the end of the last stall longer than 1 s before an 8 s window
  without one (a rough figure: `PREFIX_frames.json` lists every frame longer than 0.1 s);
  it ends too early when the viewer ingests in frames shorter than 1 s;
* `data_in_s`: from navigation to the last change of the time panel (cursor and time field)
  before `--settle` seconds without one: while a file streams in, the viewer's cursor follows
  the newest data, so this is when the last step has arrived (the load a user waits for);
* `switch_s`: from the click that selects the `time` timeline to the first 2 s window whose
  frames are all shorter than 0.5 s (with the longest stall, `switch_max_gap_s`);
* `playback_fps`: frames per second while playing `step` (Space toggles playback; the time
  field is saved before and after as `*_play_from.png` / `*_play_to.png` to read how far
  playback went).

Screenshots: `PREFIX_default.png` (the default layout after loading, at the time cursor the
viewer chose), `PREFIX_time.png` (after the switch to `time`), `PREFIX_seek.png` (after typing
`--seek` seconds, or `--seek-step` on the current timeline, into the time field), and the
figures in `PREFIX_timing.json` (written as they come), with `console_warnings` (the viewer's
warnings about timelines, e.g. a layout naming one the recording does not have yet).

The coordinates of the time panel's controls (timeline menu, its `time` entry, time field)
default to those of cablesim's layout in Rerun 0.36.3 at 1600x1000 (collapsed time panel);
for a recording with an expanded time panel (cablesim before issue 15) pass
`--timeline-menu 129,865 --time-menu-item 143,940 --time-field 345,865`.
"""

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

PROBE = """
window.__gaps = [];
window.__last = performance.now();
window.__t0 = performance.timeOrigin;
function __tick(t) {
  window.__gaps.push([window.__last, t]);
  window.__last = t;
  requestAnimationFrame(__tick);
}
requestAnimationFrame(__tick);
"""


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def frames(page, since_ms):
    """Frame (start, end) pairs in ms since navigation with end >= since_ms."""
    g = page.evaluate(f"window.__gaps.filter(x => x[1] >= {since_ms})")
    return [(a, b) for a, b in g]


def now_ms(page):
    return page.evaluate("performance.now()")


def wait_quiet(page, since_ms, gap_ms, window_ms, timeout_s):
    """Waits until a window of `window_ms` whose frame gaps are all below `gap_ms`; returns the
    end of the last frame gap above `gap_ms` before it (ms), and the longest gap."""
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        time.sleep(1.0)
        f = frames(page, since_ms)
        if not f:
            continue
        t_now = f[-1][1]
        long = [b for a, b in f if b - a > gap_ms]
        last_long = long[-1] if long else since_ms
        if t_now - last_long >= window_ms:
            return last_long, max(b - a for a, b in f)
    f = frames(page, since_ms)
    return None, (max(b - a for a, b in f) if f else None)


def main():
    # A SIGTERM (timeout) still stops the viewer server below.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recording")
    ap.add_argument("--out", default=".")
    ap.add_argument("--prefix", default=None)
    ap.add_argument("--rerun", default=shutil.which("rerun") or "rerun")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    ap.add_argument("--load-timeout", type=float, default=240)
    ap.add_argument("--seek", type=float, default=None, help="simulation time to show (time timeline)")
    ap.add_argument("--seek-step", type=int, default=None, help="step to show (step timeline, no switch)")
    ap.add_argument("--switch-timeline", action="store_true", help="measure the step -> time switch")
    ap.add_argument("--no-switch", action="store_true",
                    help="the recording opens on `time` (compare, study view): --seek types into its field")
    ap.add_argument("--playback", type=float, default=0, help="seconds of playback to measure")
    ap.add_argument("--timeline-menu", default="129,986", help="x,y of the timeline menu")
    ap.add_argument("--time-menu-item", default="143,960", help="x,y of the `time` entry of the menu")
    ap.add_argument("--time-field", default="1532,986", help="x,y of the time field")
    ap.add_argument("--extra-wait", type=float, default=3)
    ap.add_argument("--settle", type=float, default=10,
                    help="seconds without a change of the time panel that end the load (data_in_s)")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    prefix = os.path.join(a.out, a.prefix or os.path.splitext(os.path.basename(a.recording))[0])
    os.makedirs(a.out, exist_ok=True)
    web, grpc = free_port(), free_port()
    log = open(prefix + "_server.log", "w")
    srv = subprocess.Popen(
        [a.rerun, "--web-viewer", "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
         "--port", str(grpc), a.recording],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    timing = {"recording": a.recording, "size_bytes": os.path.getsize(a.recording)}

    def save():
        json.dump(timing, open(prefix + "_timing.json", "w"), indent=1)

    try:
        time.sleep(3)
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl"
        xy = lambda s: tuple(float(v) for v in s.split(","))
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=a.chromium, headless=True, args=[
                "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--ignore-gpu-blocklist", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run"])
            ctx = b.new_context(viewport={"width": a.width, "height": a.height})
            ctx.add_init_script(PROBE)
            pg = ctx.new_page()
            logs = []
            pg.on("console", lambda m: logs.append(f"{m.type}: {m.text}"[:400]))
            pg.goto(url)
            end, gap = wait_quiet(pg, 0, 1000, 8000, a.load_timeout)
            timing["load_s"] = None if end is None else round(end / 1000, 2)
            timing["load_max_gap_s"] = None if gap is None else round(gap / 1000, 2)
            save()
            field = dict(x=0, y=xy(a.time_field)[1] - 15, width=a.width, height=30)
            # While a file streams in, the viewer's time cursor follows the newest data: the
            # time panel (cursor, field) stops changing once the last step has arrived.  The
            # frame-stall figure above ends earlier when the viewer ingests in short frames.
            t_nav = time.time() - now_ms(pg) / 1000
            last, last_change = pg.screenshot(clip=field), time.time()
            while time.time() - last_change < a.settle and time.time() - t_nav < a.load_timeout:
                time.sleep(1.0)
                cur = pg.screenshot(clip=field)
                if cur != last:
                    last, last_change = cur, time.time()
            timing["data_in_s"] = round(last_change - t_nav, 2)
            save()
            time.sleep(a.extra_wait)
            pg.screenshot(path=prefix + "_default.png", timeout=120000)

            def playing():
                one = pg.screenshot(clip=field)
                time.sleep(1.5)
                return pg.screenshot(clip=field) != one

            def toggle_until(want):
                for _ in range(3):
                    if playing() == want:
                        return True
                    pg.mouse.click(a.width / 2, 12)  # focus without selecting anything
                    pg.keyboard.press("Space")
                    time.sleep(1)
                return playing() == want

            if a.playback > 0:
                timing["play_started"] = toggle_until(True)
                t_from = time.time()
                pg.screenshot(path=prefix + "_play_from.png", clip=field)
                t0 = now_ms(pg)
                time.sleep(a.playback)
                f = frames(pg, t0)
                pg.screenshot(path=prefix + "_play_to.png", clip=field)
                # Read the two time fields off the crops: steps / this many seconds.
                timing["play_field_interval_s"] = round(time.time() - t_from, 2)
                span = (f[-1][1] - t0) / 1000 if f else a.playback
                timing["playback_s"] = round(span, 2)
                timing["playback_fps"] = round(len(f) / span, 2) if span > 0 else None
                timing["playback_max_frame_s"] = round(max(b - a for a, b in f) / 1000, 2) if f else None
                save()
                pg.screenshot(path=prefix + "_played.png", timeout=120000)
            timing["paused"] = toggle_until(False)
            if (a.switch_timeline or a.seek is not None) and not a.no_switch:
                pg.mouse.click(*xy(a.timeline_menu))
                time.sleep(1.5)
                pg.screenshot(path=prefix + "_menu.png")
                t0 = now_ms(pg)
                pg.mouse.click(*xy(a.time_menu_item))
                end, gap = wait_quiet(pg, t0, 250, 2000, 900)
                timing["switch_s"] = None if end is None else round((end - t0) / 1000, 2)
                timing["switch_max_gap_s"] = None if gap is None else round(gap / 1000, 2)
                save()
                time.sleep(a.extra_wait)
                pg.screenshot(path=prefix + "_time.png", timeout=120000)
            if a.seek is not None or a.seek_step is not None:
                pg.mouse.dblclick(*xy(a.time_field))
                time.sleep(0.5)
                pg.keyboard.press("Control+A")
                pg.keyboard.type(f"{a.seek}s" if a.seek is not None else str(a.seek_step))
                pg.keyboard.press("Enter")
                time.sleep(1)
                t0 = now_ms(pg)
                end, gap = wait_quiet(pg, t0, 500, 2000, 180)
                timing["seek_s"] = None if end is None else round((end - t0) / 1000, 2)
                save()
                time.sleep(a.extra_wait)
                pg.mouse.move(a.width - 5, 5)
                time.sleep(1)
                pg.screenshot(path=prefix + "_seek.png", timeout=120000)
            open(prefix + "_console.log", "w").write("\n".join(logs))
            # Every frame gap longer than 100 ms: (start s, length s), for a closer look.
            json.dump([(round(a_ / 1000, 2), round((b_ - a_) / 1000, 2)) for a_, b_ in frames(pg, 0) if b_ - a_ > 100],
                      open(prefix + "_frames.json", "w"))
            # The viewer's notifications are logged to the console too (e.g. a blueprint
            # naming a timeline the recording does not have yet).
            timing["console_warnings"] = sorted({
                l[:160] for l in logs
                if l.startswith(("warning", "error")) and ("not found" in l or "Timeline" in l)})
            b.close()
    finally:
        os.killpg(srv.pid, signal.SIGTERM)
        srv.wait(10)
    json.dump(timing, open(prefix + "_timing.json", "w"), indent=1)
    print(json.dumps(timing))


if __name__ == "__main__":
    sys.exit(main())
