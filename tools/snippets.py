#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""snippets.py - the shell and Python snippets of README.md and docs/*.md:
every fenced block marked ```sh or ```python (at the margin, or indented
with the list item it is in), with where it is and whether it is to be
skipped.  A block is skipped when the line just above its fence (blank
lines aside) is a comment <!-- snippet: skip REASON -->, REASON saying
why (it needs the hardware, root, another machine).

    snippets.py list [FILE...]            one line a block: NAME LANG LINES [skip: REASON]
    snippets.py write DIR [FILE...]       each block to DIR/NNN.sh or .py, and DIR/index
    snippets.py check [FILE...]           exit 1, naming each, if a code block would escape
                                          the above: an indented (4-space) code block, a
                                          fenced block with no info string, shell or Python
                                          marked otherwise (```bash, ```console, ```py, ...),
                                          ```sh or ```python with more after it, or in ~~~

Every code block says what it is: ```sh and ```python run (or are skipped
with their reason), ```text, ```yaml, ```c, ```json, ```ini ... are shown.
"""
import glob
import os
import re
import sys

FENCE = re.compile(r"^( *)```(sh|python)\s*$")
SKIP = re.compile(r"^\s*<!--\s*snippet:\s*skip\s+(.*?)\s*-->\s*$")
# CommonMark's fence (up to 3 spaces in, 3 or more ` or ~) and list item
ANY_FENCE = re.compile(r"^( *)(`{3,}|~{3,})(.*)$")
LIST_ITEM = re.compile(r"^( *)([-*+]|\d{1,9}[.)])( +)\S")
# info strings of shell and Python code that would not run
NOT_RUN = {"bash", "shell", "console", "shell-session", "shellsession", "zsh", "ksh", "dash",
           "posix", "sh-session", "py", "python3", "py3", "pycon", "ipython", "pytb"}


def blocks(path):
    lines = open(path, encoding="utf-8").read().split("\n")
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, lead = i, len(m.group(1))  # a fence in a list item is indented with it
        j = start - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        skip = SKIP.match(lines[j]).group(1) if j >= 0 and SKIP.match(lines[j]) else None
        i += 1
        body = []
        while i < len(lines) and lines[i].strip() != "```":
            line = lines[i]
            body.append(line[lead:] if not line[:lead].strip() else line.lstrip())
            i += 1
        yield f"{path}:{start + 1}", m.group(2), "\n".join(body) + "\n", skip
        i += 1


def fence_problem(path, n, fence, info):
    """What is wrong with the @fence at line @n (@info: its info string), or None."""
    lang = info.split()[0].lower() if info.split() else ""
    if fence[0] == "~" and lang in ("sh", "python"):
        return f"{path}:{n}: {fence}{lang}: only ```{lang} is run"
    if not lang:
        return f"{path}:{n}: a fenced block with no info string: ```sh or ```python to " \
               "run it, ```text (or yaml, c, json, ini ...) to show it"
    if lang in NOT_RUN:
        return f"{path}:{n}: ```{lang} is shell or Python that would not run: ```sh or " \
               "```python (with <!-- snippet: skip REASON --> if it cannot), or ```text " \
               "for output"
    if lang in ("sh", "python") and (info.strip() != lang or not info.startswith(lang)):
        return f"{path}:{n}: ```{info.strip()}: only ```{lang}, with nothing after it, is run"
    return None


def check_file(path):
    """The code blocks of @path that escape the snippets' test, one message each."""
    lines = open(path, encoding="utf-8").read().split("\n")
    bad, fence, blank, list_col, code = [], None, True, None, False
    for n, line in enumerate(lines, 1):
        m = ANY_FENCE.match(line)
        indent = len(line) - len(line.lstrip(" "))
        if code and (not line.strip() or indent >= (list_col or 0) + 4):
            continue  # the rest of an indented code block, named at its first line
        code = False
        if fence:  # inside a fenced block: only its closing fence counts
            if m and m.group(2)[0] == fence[0] and len(m.group(2)) >= len(fence) \
                    and not m.group(3).strip():
                fence = None
            blank = False
            continue
        if m and len(m.group(1)) - (list_col or 0) < 4:
            fence = m.group(2)
            problem = fence_problem(path, n, fence, m.group(3))
            if problem:
                bad.append(problem)
            continue
        if not line.strip():
            blank = True
            continue
        item = LIST_ITEM.match(line)
        if list_col is not None and indent < list_col and not item and blank:
            list_col = None  # the list ended
        if item and indent < (list_col or 0) + 4:
            list_col = len(item.group(1)) + len(item.group(2)) + len(item.group(3))
        # four columns in from the text's margin (the list item's, in a list), after a blank
        if blank and (indent >= (list_col or 0) + 4 or line.startswith("\t")):
            bad.append(f"{path}:{n}: an indented code block: fence it, ```sh or ```python "
                       "to run it, ```text (or yaml, c, json, ini ...) to show it")
            code = True
            continue
        blank = False
    return bad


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
    if len(argv) >= 2 and argv[1] == "check":
        bad = [b for f in files(argv[2:]) for b in check_file(f)]
        for b in bad:
            print(b)
        return 1 if bad else 0
    sys.stderr.write(__doc__)
    return 64


if __name__ == "__main__":
    sys.exit(main(sys.argv))
