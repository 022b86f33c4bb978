#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""snippets.py - the shell and Python snippets of README.md and docs/*.md:
every fenced block marked ```sh or ```python, with where it is and whether
it is to be skipped.  A block is skipped when the line just above its fence
(blank lines aside) is a comment <!-- snippet: skip REASON -->, REASON
saying why (it needs the hardware, root, another machine).

    snippets.py list [FILE...]            one line a block: NAME LANG LINES [skip: REASON]
    snippets.py write DIR [FILE...]       each block to DIR/NNN.sh or .py, and DIR/index
"""
import glob
import os
import re
import sys

FENCE = re.compile(r"^```(sh|python)\s*$")
SKIP = re.compile(r"^<!--\s*snippet:\s*skip\s+(.*?)\s*-->\s*$")


def blocks(path):
    lines = open(path, encoding="utf-8").read().split("\n")
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start = i
        j = start - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        skip = SKIP.match(lines[j]).group(1) if j >= 0 and SKIP.match(lines[j]) else None
        i += 1
        body = []
        while i < len(lines) and lines[i] != "```":
            body.append(lines[i])
            i += 1
        yield f"{path}:{start + 1}", m.group(1), "\n".join(body) + "\n", skip
        i += 1


def files(args):
    return args or ["README.md"] + sorted(glob.glob("docs/*.md"))


def main(argv):
    if len(argv) >= 2 and argv[1] == "list":
        for name, lang, body, skip in (b for f in files(argv[2:]) for b in blocks(f)):
            print(name, lang, body.count("\n"), f"skip: {skip}" if skip else "")
        return 0
    if len(argv) >= 3 and argv[1] == "write":
        out = argv[2]
        os.makedirs(out, exist_ok=True)
        with open(os.path.join(out, "index"), "w") as idx:
            for n, (name, lang, body, skip) in enumerate(
                    (b for f in files(argv[3:]) for b in blocks(f)), 1):
                ext = "sh" if lang == "sh" else "py"
                fn = f"{n:03d}.{ext}"
                with open(os.path.join(out, fn), "w") as f:
                    f.write(body)
                idx.write(f"{fn}\t{name}\t{skip or ''}\n")
        return 0
    sys.stderr.write(__doc__)
    return 64


if __name__ == "__main__":
    sys.exit(main(sys.argv))
