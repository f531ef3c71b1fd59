"""Regenerate the output blocks of README.md: every ``granmc ...`` line in a
code block that is followed by an output block is run from the repository
root, and the output block is replaced by what it printed (stdout; the run
example also names its stderr lines in the text).  Timings change from run to
run; every other number is the code's.

    python scripts/readme_outputs.py            # rewrite README.md in place
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")
BLOCK = re.compile(r"```\n(granmc [^\n]*|[^\n]*\.venv/bin/granmc [^\n]*)\n```\n\n```\n(.*?)```\n", re.S)


def run(line: str) -> str:
    cmd = line.split(" && ")[-1].replace(".venv/bin/granmc", "granmc")
    argv = [sys.executable, "-m", "granmc", *cmd.split()[1:]]
    with tempfile.TemporaryDirectory() as d:      # files a command writes land here
        for name in os.listdir(ROOT):
            if not name.startswith("."):
                os.symlink(os.path.join(ROOT, name), os.path.join(d, name))
        out = subprocess.run(argv, capture_output=True, text=True, cwd=d,
                             env={**os.environ, "PYTHONPATH": ROOT})
    err = [ln for ln in out.stderr.splitlines() if not ln.startswith("granmc: compiling")]
    if not out.stdout.strip():
        return "\n".join(err) + "\n"
    warn = [ln for ln in err if ln.startswith("granmc: warning")]   # shown after stdout
    return out.stdout + "".join(ln + "\n" for ln in warn)


def main() -> None:
    with open(README) as f:
        text = f.read()
    text = BLOCK.sub(lambda m: f"```\n{m.group(1)}\n```\n\n```\n{run(m.group(1))}```\n", text)
    with open(README, "w") as f:
        f.write(text)
    print(f"rewrote {README}")


if __name__ == "__main__":
    main()
