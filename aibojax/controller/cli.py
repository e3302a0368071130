"""``aibojax-controller``: run the live session with its browser client, or talk to one.

    aibojax-controller run [--robots 4 | --scene FILE] [--port 8080]   # open the page
    aibojax-controller send session action=play value=0
    aibojax-controller send --robot 1 walk direction=0 speed=0.8 turn=0
    aibojax-controller send ball x=0.5 y=0 vx=1 vy=0
    aibojax-controller status

``run`` starts the session's UDP server (127.0.0.1 unless ``--host``) and the browser
client, a UDP client of it, on ``--port``. The shared secret comes from ``--secret``,
``--secret-file`` or ``AIBOJAX_CONTROLLER_SECRET``; without one, ``run`` writes a random
secret to ``~/.aibojax-controller-secret`` (mode 600), which ``send`` and ``status``
read by default.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
import time
from pathlib import Path

from aibojax.controller import protocol as P
from aibojax.controller.scene import STRATEGIES
from aibojax.controller.udp import DEFAULT_PORT, ControllerClient

SECRET_FILE = Path.home() / ".aibojax-controller-secret"


def _secret(args, create: bool) -> bytes:
    value = args.secret or os.environ.get("AIBOJAX_CONTROLLER_SECRET")
    path = args.secret_file or (None if value else SECRET_FILE)
    if path and not Path(path).exists() and create:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32) + "\n")
        print(f"wrote a new controller secret to {path}")
    if path and not Path(path).exists():
        raise SystemExit(f"controller secret file {path} not found: start `run` first, "
                         "or give --secret / --secret-file")
    return P.load_secret(value, str(path) if path and not value else None)


def _value(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def _load_tables(args):
    """The vision tables: --vision-tables DIR, else the shipped defaults; --no-vision none."""
    from aibojax.vision.default_tables import load_default_tables
    from aibojax.vision.pipeline import load_tables, table_paths

    if args.no_vision:
        return None
    return load_tables(*table_paths(args.vision_tables)) if args.vision_tables else \
        load_default_tables()


class Running:
    """A started session, its UDP server, its real-time loop and the browser client."""

    def __init__(self, session, secret: bytes, host: str = "127.0.0.1", udp_port: int = 0,
                 gui_host: str = "127.0.0.1", port: int = 8080, scene_dir: str = "scenes"):
        from aibojax.controller.app import ControllerApp
        from aibojax.controller.session import RealtimeLoop
        from aibojax.controller.udp import ControllerServer

        self.session = session
        self.server = ControllerServer(secret, session.submit, host, udp_port)
        self.loop = RealtimeLoop(session, self.server).start()
        self.server.start()
        self.client = ControllerClient(secret, self.server.address,
                                       sender=os.getpid() & 0xFFFF)
        self.app = ControllerApp(self.client, gui_host, port, scene_dir).start()
        self.url = f"http://{gui_host}:{self.app.server.get_port()}"

    def close(self) -> None:
        self.app.close()
        self.loop.stop()
        self.client.close()
        self.server.close()


def run(args) -> None:
    import jax

    from aibojax.controller.scene import default_scene, load_scene
    from aibojax.controller.session import Session

    cache = Path.home() / ".cache" / "aibojax" / "jax"
    jax.config.update("jax_compilation_cache_dir", str(cache))
    secret = _secret(args, create=True)
    scene = load_scene(args.scene) if args.scene else default_scene(args.robots)
    if args.strategy:  # every robot plays it (a player strategy runs the closed loop)
        for r in scene.robots:
            r.strategy = args.strategy
    print(f"building the world ({len(scene.robots)} robots) and compiling ...", flush=True)
    session = Session(scene, localizer=None if args.localizer == "off" else args.localizer,
                      localizer_size=args.localizer_size, seed=args.seed,
                      tables=_load_tables(args), loop_localization=args.loop_localization)
    session.warm_up()
    session.playing = args.play
    running = Running(session, secret, args.host, args.udp_port, args.gui_host, args.port,
                      args.scene_dir)
    print(f"AIBO Controller at {running.url} (UDP {running.server.address[0]}:"
          f"{running.server.address[1]}); Ctrl-C stops", flush=True)
    print(f"without a GPU: open {running.url}/?fixedDpr=0.5 in Chromium started with "
          "--disable-gpu-compositing (README, AIBO Controller)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        running.close()


def send(args) -> None:
    client = ControllerClient(_secret(args, create=False), (args.server, args.udp_port),
                              sender=args.sender, listen=False)
    payload = {}
    for item in args.fields:
        if "=" not in item:
            raise SystemExit(f"field {item!r}: write name=value")
        k, v = item.split("=", 1)
        payload[k] = _value(v)
    robot = {"ball": P.BALL, "session": P.SESSION}.get(str(args.robot), None)
    robot = int(args.robot) if robot is None else robot
    try:
        client.send(args.kind, robot, **payload)
    except P.ProtocolError as e:
        raise SystemExit(f"not sent: {e}") from None
    finally:
        client.close()
    print(f"sent {args.kind} to robot {args.robot}: {payload}")


def status(args) -> None:
    client = ControllerClient(_secret(args, create=False), (args.server, args.udp_port),
                              sender=args.sender)
    try:
        client.subscribe()
        deadline = time.time() + args.timeout
        while (P.SESSION, P.TELEMETRY) not in client.view.latest and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
        if not client.view.latest:
            raise SystemExit(f"no status from {args.server}:{args.udp_port} in {args.timeout} s")
        out = {f"{'session' if r == P.SESSION else f'robot {r}'}": s.payload
               for (r, ch), s in sorted(client.view.latest.items()) if ch == P.TELEMETRY}
        print(json.dumps(out, indent=1))
    finally:
        client.close()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="aibojax-controller", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--secret", help="shared secret (hex or text, >= 16 bytes)")
    common.add_argument("--secret-file", help="file whose first line is the secret")
    common.add_argument("--udp-port", type=int, default=DEFAULT_PORT)
    r = sub.add_parser("run", parents=[common], help="live session + browser client")
    r.add_argument("--robots", type=int, default=4)
    r.add_argument("--scene", help="scene file (JSON, see aibojax.controller.scene)")
    r.add_argument("--host", default="127.0.0.1", help="UDP bind address")
    r.add_argument("--gui-host", default="127.0.0.1", help="web page bind address")
    r.add_argument("--port", type=int, default=8080, help="web page port")
    r.add_argument("--localizer", default="mcl", help="a localization method, or off")
    r.add_argument("--localizer-size", type=int, default=256)
    r.add_argument("--vision-tables", help="folder written by train/vision.py (colour "
                   "LUT and distortion tables); default: the shipped assets/vision")
    r.add_argument("--no-vision", action="store_true",
                   help="camera image only, no vision pipeline (starts faster)")
    r.add_argument("--strategy", choices=STRATEGIES,
                   help="every robot's strategy; fuzzy_tsd, all_attack, all_defence and "
                   "random run the closed loop (compiles for minutes on a 2-core CPU)")
    r.add_argument("--loop-localization", default="plpdl",
                   help="the closed-loop robots' localization method")
    r.add_argument("--scene-dir", default="scenes")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--play", action="store_true", help="start playing at once")
    s = sub.add_parser("send", parents=[common], help="send one signed command")
    s.add_argument("kind", choices=sorted(P.FIELDS))
    s.add_argument("fields", nargs="*", help="name=value pairs (see --help of the protocol)")
    s.add_argument("--robot", default="session", help="robot index, 'ball' or 'session'")
    s.add_argument("--server", default="127.0.0.1")
    s.add_argument("--sender", type=int, default=2)
    t = sub.add_parser("status", parents=[common], help="print the newest telemetry")
    t.add_argument("--server", default="127.0.0.1")
    t.add_argument("--sender", type=int, default=3)
    t.add_argument("--timeout", type=float, default=3.0)
    args = ap.parse_args(argv)
    {"run": run, "send": send, "status": status}[args.cmd](args)


if __name__ == "__main__":
    main(sys.argv[1:])
