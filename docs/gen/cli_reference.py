"""MkDocs (gen-files) script: the command line reference, each subcommand's ``--help`` as
argparse prints it (so a new subcommand appears without a docs edit)."""

from __future__ import annotations

import contextlib
import io
import re

import mkdocs_gen_files

from wgpu_shade import cli

PAGE = "reference/cli.md"


def help_text(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            cli.main(argv)
        except SystemExit:
            pass
    return out.getvalue()


def commands(top: str) -> list[str]:
    m = re.search(r"\{([\w,-]+)\}", top)
    return m.group(1).split(",") if m else []


top = help_text(["--help"])
with mkdocs_gen_files.open(PAGE, "a") as f:
    f.write("\n\n## `wgpu-shade`\n\n```text\n" + top.rstrip() + "\n```\n")
    for cmd in commands(top):
        if cmd == "bench":  # its options are the benchmark script's (the bench extra)
            f.write("\n## `wgpu-shade bench`\n\nThe speed-against-accuracy benchmark, "
                    "`benchmarks/tradeoff.py` (needs the `bench` extra); its options: "
                    "`wgpu-shade bench --help`. See [Speed against accuracy]"
                    "(../benchmarks/tradeoff.md).\n")
            continue
        text = help_text([cmd, "--help"]).rstrip()
        f.write(f"\n## `wgpu-shade {cmd}`\n\n```text\n{text}\n```\n")
