"""How many renders the explorer sends for a burst of slider moves, and how soon after the
last move its image is in: 20 moves of one slider (shading_phong's n), a given gap apart, in
Debian's chromium (playwright, ``executable_path``) against a ``wgpu-shade serve`` subprocess.

    PYTHONPATH=. .venv/bin/python benchmarks/explorer_debounce.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from explorer import start_server  # noqa: E402

IDLE = ("() => window.explorer.shown > 0 && window.explorer.shown === window.explorer.seq "
        "&& !window.explorer.pending")
MOVE = ("(e, v) => { e.value = v; e.dispatchEvent(new Event('input', {bubbles: true})); }")
GAPS_MS = (0, 10, 30, 100)  # the page's debounce is 60 ms


def measure(url: str, repeats: int) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium",
                              args=["--no-sandbox", "--disable-gpu"])
        page = b.new_page()
        reqs: list = []
        page.on("request", lambda r: r.url.endswith("/render") and reqs.append(r))
        page.goto(url + "/?figure=shading_phong")
        page.wait_for_function(IDLE, timeout=60_000)
        print("| gap between moves | renders sent per 20 moves | last image after the last "
              "move (median ms) |\n|---|---|---|")
        for gap in GAPS_MS:
            counts, settle = [], []
            for rep in range(repeats):
                n = len(reqs)
                for i in range(20):
                    page.eval_on_selector('[data-path="materials.m.shininess"]', MOVE,
                                          100 + i + rep)
                    time.sleep(gap / 1000)
                t = time.perf_counter()
                page.wait_for_function(IDLE, timeout=60_000)
                counts.append(len(reqs) - n)
                settle.append(1e3 * (time.perf_counter() - t))
            print(f"| {gap} ms | {counts} | {statistics.median(settle):.0f} |")
        b.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "server.log")
        try:
            measure(url, args.repeats)
        finally:
            proc.terminate()
            proc.wait(30)


if __name__ == "__main__":
    main()
