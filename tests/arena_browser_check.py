"""Planner Arena, in a real browser, shows a run exported by ``bench export``.

``python tests/arena_browser_check.py [OUT]`` (``make arena-check``): runs the smoke
suite, exports it with ``bench export --ompl-db``, starts Planner Arena (``shiny run
plannerarena.app:app``) on 127.0.0.1 with that database, loads the page in headless
Chromium (Debian's ``chromium``, installed with apt-get when missing), checks that the
run's planners and levels are on the rendered page, and keeps a screenshot in OUT
(default ``results/arena-check``). Exit status 0 when every name was found.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--window-size=1400,1000",
                  "--virtual-time-budget=20000"]


def chromium() -> str:
    """The Chromium binary, installed from Debian's packages when missing."""
    found = shutil.which("chromium")
    if found:
        return found
    if not shutil.which("apt-get"):
        sys.exit("arena check: chromium is missing and apt-get is not available to install it")
    print("arena check: installing Debian's chromium (apt-get) ...", flush=True)
    subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True,
                   stdout=subprocess.DEVNULL)
    found = shutil.which("chromium")
    if not found:
        sys.exit("arena check: apt-get installed no chromium binary")
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(url: str, timeout_s: float = 90.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with urllib.request.urlopen(url, timeout=5) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    sys.exit(f"arena check: Planner Arena did not answer on {url} in {timeout_s:.0f} s")


def _chromium(browser: str, *args: str) -> str:
    with tempfile.TemporaryDirectory() as prof:
        return subprocess.run([browser, *CHROMIUM_FLAGS, f"--user-data-dir={prof}", *args],
                              capture_output=True, text=True, timeout=120, check=True).stdout


def browse(browser: str, url: str, out: Path, want: list[str], tries: int = 3) -> list[str]:
    """The names in ``want`` missing from the page's DOM after its scripts ran, asked up to
    ``tries`` times (the tables arrive over the app's websocket, late on a busy machine),
    and a screenshot at ``out``."""
    missing = want
    for _ in range(tries):
        dom = _chromium(browser, "--dump-dom", url)
        missing = [name for name in want if f">{name}<" not in dom and f'"{name}"' not in dom]
        if not missing:
            break
    _chromium(browser, f"--screenshot={out}", url)
    return missing


def main(out: Path) -> int:
    browser = chromium()
    out.mkdir(parents=True, exist_ok=True)
    run, db = out / "smoke", out / "smoke.db"
    subprocess.run([BIN / "bench", "run", "--suite", "smoke", "--out", str(run), "--force",
                    "--workers", "2", "--no-progress", "--no-report"], check=True)
    subprocess.run([BIN / "bench", "export", str(run), "--ompl-db", str(db)], check=True)
    df = pd.read_csv(run / "episodes.csv")
    want = [*dict.fromkeys(df["controller"]), *dict.fromkeys(df["level"])]
    port = free_port()
    server = subprocess.Popen([BIN / "shiny", "run", "--host", "127.0.0.1", "--port",
                               str(port), "plannerarena.app:app"],
                              env={**os.environ, "DATABASE": str(db)},
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        url = f"http://127.0.0.1:{port}/"
        wait_for(url)
        missing = browse(browser, url, out / "planner_arena.png", want)
    finally:
        server.terminate()
        server.wait(timeout=30)
    if missing:
        print(f"arena check: FAILED, not on the page: {', '.join(missing)}")
        return 1
    print(f"arena check: Planner Arena shows {', '.join(want)}; screenshot "
          f"{out / 'planner_arena.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results" / "arena-check"))
