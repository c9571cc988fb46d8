"""The glTF mutation fuzzer at length, through a real `wgpu-shade serve` on 127.0.0.1: N mutated
copies of examples/meshes/AlphaBlendModeTest.glb (wgpu_shade.testing.fuzz), each uploaded and
rendered; counts the replies by status, the device resets, the distinct error texts and any
text that shows Python's internals.

    python benchmarks/glb_fuzz.py --cases 1000 [--seed 25] [--out FILE]

Results: docs/benchmarks/hardening.md.
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import re
import sys
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hardening import serve  # noqa: E402  (the same server start)

from wgpu_shade.testing.fuzz import mutate, read_glb, write_glb  # noqa: E402

GLB = Path(__file__).resolve().parents[1] / "examples" / "meshes" / "AlphaBlendModeTest.glb"
SCENE = {"render": {"width": 24, "height": 24}, "lights": [{"position": [1, 1, 2, 0]}],
         "meshes": [{"file": "m.glb"}]}
INTERNALS = re.compile(r"https?://|0x[0-9a-f]{4,}|Traceback|NoneType|numpy\.|pydantic|"
                       r"\[type=|sys\.\w|Plugin\.|No module named|object has no attribute|"
                       r"\b(?:TypeError|KeyError|IndexError|AttributeError|ValueError)\b")


def resets(c: httpx.Client) -> float:
    m = re.search(r"^wgpu_shade_device_resets_total (\S+)$", c.get("/metrics").text, re.M)
    return float(m[1]) if m else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=25)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    doc, rest = read_glb(GLB.read_bytes())
    rng = random.Random(args.seed)
    statuses: collections.Counter = collections.Counter()
    texts, leaks = set(), []
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        proc, url = serve(Path(tmp) / "log", 30.0)
        try:
            with httpx.Client(base_url=url, timeout=120, headers={"X-Wgpu-Shade": "1"}) as c:
                before = resets(c)
                for _ in range(args.cases):
                    body = write_glb(mutate(doc, rng), rest)
                    r = c.post("/render", data={"scene": json.dumps(SCENE)},
                               files=[("files", ("m.glb", body))])
                    statuses[r.status_code] += 1
                    if r.status_code != 200:
                        detail = r.json().get("detail", "")
                        texts.add(detail)
                        if INTERNALS.search(detail):
                            leaks.append(detail)
                after = resets(c)
        finally:
            proc.terminate()
            proc.wait(30)
    lines = [f"`python benchmarks/glb_fuzz.py --cases {args.cases} --seed {args.seed}`", "",
             "| | |", "|---|---|", f"| cases | {args.cases} |"]
    lines += [f"| status {s} | {n} |" for s, n in sorted(statuses.items())]
    lines += [f"| device resets | {after - before:g} |", f"| distinct error texts | {len(texts)} |",
              f"| texts showing internals | {len(leaks)} |"]
    table = "\n".join(lines)
    print(table)
    for t in leaks[:10]:
        print("LEAK:", t)
    if args.out:
        args.out.write_text("# glTF mutation fuzzer\n\n" + table + "\n")


if __name__ == "__main__":
    main()
