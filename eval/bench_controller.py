"""How fast the AIBO Controller's page updates with robots streaming, in headless Chromium.

Starts a live session (``--robots`` robots playing, the scripted agents and the chosen
localizer), its UDP server and the browser client, opens the page in the system's
Chromium (software WebGL, as on a machine without a GPU) and counts over ``--seconds``:

- ``page_fps``: requestAnimationFrame callbacks per second (the page's frame rate: how
  often the browser can produce a frame and answer input);
- ``view_fps``: frames in which the 3D view was drawn (WebGL ``clear`` calls, counted
  once per animation frame; the viewer draws on demand, so this is its update rate);
- ``telemetry_hz``: changes per second of the selected robot's telemetry text (its pose);
- ``camera_hz``: changes per second of the selected robot's camera image (the debug panel,
  which updates slower by design);
- on the server: ``app_hz`` (the client's panel updates), ``sim_speed`` (simulated over
  wall seconds), the messages viser queued for the page per second (``gui_msgs_hz``:
  widget updates, ``scene_msgs_hz``: 3D node updates) and the CPU cores used by the
  Python process and by Chromium.

The machine is shared: the load average is recorded with each row. Rows for
``--viewports`` and ``--queries`` (the 3D view's pixels dominate software rendering).

    python eval/bench_controller.py --out out/bench/controller.json
    python eval/bench_controller.py --robots 8 --localizer mcl --seconds 10
"""

from __future__ import annotations

import argparse
import collections
import itertools
import os
import shutil
import socket
import sys
import time

COUNTERS = """
(() => {
  window.__bench = {clears: 0};
  for (const C of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!C) continue;
    const clear = C.prototype.clear;
    C.prototype.clear = function (...a) { window.__bench.clears++; return clear.apply(this, a); };
  }
})();
"""

MEASURE = """(seconds) => new Promise(done => {
  const b = window.__bench, t0 = performance.now();
  let raf = 0, drawn = 0, lastClears = b.clears, text = 0, cam = 0;
  const md = () => [...document.querySelectorAll('p')].map(p => p.innerText)
      .find(t => t.includes('true pose')) || '';
  const img = () => [...document.querySelectorAll('img')].map(i => i.src).join(' ');
  let lastText = md(), lastImg = img();
  function frame() {
    raf++;
    if (b.clears !== lastClears) { drawn++; lastClears = b.clears; }
    const t = md(); if (t !== lastText) { text++; lastText = t; }
    const i = img(); if (i !== lastImg) { cam++; lastImg = i; }
    const s = (performance.now() - t0) / 1000;
    if (s < seconds) requestAnimationFrame(frame);
    else done({page_fps: raf / s, view_fps: drawn / s, telemetry_hz: text / s,
               camera_hz: cam / s});
  }
  requestAnimationFrame(frame);
})"""


def _parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--localizer", default="off", help="a localization method, or off")
    ap.add_argument("--vision", action="store_true",
                    help="run the vision pipeline on the debug camera (shipped tables)")
    ap.add_argument("--seconds", type=float, default=5.0, help="length of one measurement")
    ap.add_argument("--warmup", type=float, default=20.0,
                    help="seconds before measuring (software WebGL compiles shaders first)")
    ap.add_argument("--viewports", default="1280x800", help="comma-separated WxH")
    ap.add_argument("--queries", default=",fixedDpr=0.5",
                    help="comma-separated URL queries of the page, one row each; viser's "
                    "fixedDpr=0.5 draws the 3D view at half resolution")
    ap.add_argument("--chromium", default=os.environ.get("AIBOJAX_CHROMIUM")
                    or shutil.which("chromium") or shutil.which("chromium-browser"))
    ap.add_argument("--browser-args", default="",
                    help="extra Chromium switches, space-separated")
    ap.add_argument("--trace", default=None,
                    help="record a Chromium trace of each measurement to PATH-<row>.json "
                    "and print where each thread's time went")
    ap.add_argument("--out", default=None, help="JSON result path")
    return ap.parse_args(argv)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu(pids) -> float:
    """CPU seconds (user + system) of the processes ``pids`` that still exist."""
    total = 0.0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, IndexError, ValueError):
            pass
    return total


def _children(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/task/{p}/children") as f:
                kids = [int(k) for k in f.read().split()]
        except OSError:
            kids = []
        out += kids
        todo += kids
    return out


def count_messages(server) -> collections.Counter:
    """A counter, by message class, of what the viser ``server`` queues for its pages
    from now on (its queue is wrapped; the messages pass unchanged)."""
    counts = collections.Counter()
    ws = server._websock_server  # viser keeps its websocket server private
    queue = ws.queue_message

    def counted(message):
        counts[type(message).__name__] += 1
        queue(message)

    ws.queue_message = counted
    return counts


def measure(page, running, seconds: float, messages: collections.Counter) -> dict:
    session, app = running.session, running.app
    me, kids = os.getpid(), _children(os.getpid())
    m0 = messages.copy()
    f0, a0, t0 = session.frame_count, app.updates, time.perf_counter()
    cpu_py, cpu_browser = _cpu([me]), _cpu(kids)
    row = page.evaluate(MEASURE, seconds)
    dt = time.perf_counter() - t0
    sent = messages - m0
    gui = sum(v for k, v in sent.items() if k.startswith("Gui"))
    row.update(
        app_hz=(app.updates - a0) / dt,
        gui_msgs_hz=gui / dt, scene_msgs_hz=(sum(sent.values()) - gui) / dt,
        sim_speed=(session.frame_count - f0) * 0.008 / dt,
        python_cores=(_cpu([me]) - cpu_py) / dt,
        chromium_cores=(_cpu(kids) - cpu_browser) / dt,
        load_avg=os.getloadavg()[0],
    )
    # CPU per drawn frame does not depend on how busy the shared machine is.
    row["chromium_ms_per_frame"] = 1000 * row["chromium_cores"] / max(row["view_fps"], 1e-9)
    return row


TRACE_CATEGORIES = ["devtools.timeline", "disabled-by-default-devtools.timeline", "v8",
                    "blink", "cc", "gpu", "viz", "toplevel"]


def trace_summary(path: str, top: int = 16) -> list[dict]:
    """Where Chromium's time went in a trace file: per (process, thread, event name),
    wall and thread-CPU milliseconds per second of trace of its complete events. Nested
    events count in each of their parents too; a thread's busy time is its
    ``ThreadControllerImpl::RunTask`` row."""
    import collections
    import json

    with open(path) as f:
        events = json.load(f)["traceEvents"]
    names = {}
    for e in events:
        if e.get("ph") == "M" and e.get("name") in ("thread_name", "process_name"):
            names[(e["name"][0], e["pid"], e.get("tid"))] = e["args"]["name"]
    totals, cpu = collections.Counter(), collections.Counter()
    stamps = [e["ts"] for e in events if e.get("ph") == "X" and "dur" in e]
    seconds = (max(stamps) - min(stamps)) / 1e6
    for e in events:
        if e.get("ph") == "X" and "dur" in e:
            thread = (f"{names.get(('p', e['pid'], e.get('tid')), '')}"
                      f"{names.get(('p', e['pid'], None), e['pid'])}/"
                      f"{names.get(('t', e['pid'], e['tid']), e['tid'])}")
            totals[(thread, e["name"])] += e["dur"] / 1000.0
            cpu[(thread, e["name"])] += e.get("tdur", 0) / 1000.0
    return [{"thread": t, "event": n, "wall_ms_per_s": ms / seconds,
             "cpu_ms_per_s": cpu[(t, n)] / seconds}
            for (t, n), ms in cpu.most_common(top)]


def main(argv=None) -> None:
    args = _parse_args(argv)
    if not args.chromium:
        raise SystemExit("no Chromium: apt-get install chromium (or give --chromium)")
    from playwright import sync_api

    from aibojax.benchmark import print_table, write_report
    from aibojax.controller.cli import Running
    from aibojax.controller.scene import default_scene
    from aibojax.controller.session import Session

    tables = None
    if args.vision:
        from aibojax.vision.default_tables import load_default_tables

        tables = load_default_tables()
    session = Session(default_scene(args.robots),
                      localizer=None if args.localizer == "off" else args.localizer,
                      tables=tables)
    session.warm_up()
    session.playing = True
    running = Running(session, b"bench-controller-secret-0123456789", port=_free_port(),
                      scene_dir=os.devnull)
    rows = []
    messages = count_messages(running.app.server)
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=args.chromium,
                args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                      *args.browser_args.split()])
            for vp, query in itertools.product(args.viewports.split(","),
                                               args.queries.split(",")):
                w, h = (int(v) for v in vp.split("x"))
                page = browser.new_page(viewport={"width": w, "height": h})
                page.add_init_script(COUNTERS)
                page.goto(running.url + (f"/?{query}" if query else ""))
                page.get_by_text("Connected").wait_for(timeout=120_000)
                # The Robot tab: the 3D view, the robot's telemetry and its camera panel.
                page.get_by_role("tab", name="Robot").click(force=True)
                time.sleep(args.warmup)
                trace = None
                if args.trace:
                    trace = f"{args.trace}-{len(rows)}.json"
                    browser.start_tracing(page=page, path=trace,
                                          categories=TRACE_CATEGORIES)
                row = {"viewport": vp, "query": query or "-", "robots": args.robots,
                       "localizer": args.localizer,
                       "vision": args.vision, "browser_args": args.browser_args or "-",
                       **measure(page, running, args.seconds, messages)}
                if trace:
                    browser.stop_tracing()
                    print_table(trace_summary(trace),
                                ["thread", "event", "wall_ms_per_s", "cpu_ms_per_s"])
                rows.append(row)
                print(f"{vp}: {row}", file=sys.stderr, flush=True)
                page.close()
            browser.close()
    finally:
        running.close()
    columns = ["viewport", "query", "browser_args", "robots", "localizer", "page_fps",
               "view_fps", "telemetry_hz", "camera_hz", "app_hz", "gui_msgs_hz",
               "scene_msgs_hz", "sim_speed", "python_cores",
               "chromium_cores",
               "chromium_ms_per_frame", "load_avg"]
    print_table(rows, columns)
    if args.out:
        write_report(args.out, "controller", rows, seconds=args.seconds,
                     machine_note="software WebGL (SwiftShader), headless Chromium")


if __name__ == "__main__":
    main()
