"""Draw the before/after screenshots of docs/report.md ("Before and after").

Terminal tables: a command is run in a pseudo-terminal 80 columns wide (what a user at an
80-column terminal sees, ANSI colours kept), its first lines are drawn by rich
(``Console(record=True).export_svg``) and headless Chromium turns the SVG into a PNG.
Reports: headless Chromium screenshots the HTML page.

    python docs/img/screenshots.py table OUT.png LINES -- COMMAND...
    python docs/img/screenshots.py page OUT.png REPORT.html [HEIGHT_PX]

The "before" images were made with the code of an early commit on ``PYTHONPATH`` (see
docs/report.md for the commands).
"""
from __future__ import annotations

import fcntl
import os
import pty
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import termios
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def run_in_pty(cmd: list[str], cols: int = 80) -> str:
    """The output (stdout and stderr, ANSI kept) of ``cmd`` in a terminal ``cols`` wide."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 60, cols, 0, 0))
    env = dict(os.environ, COLUMNS=str(cols), TERM="xterm-256color")
    p = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, env=env, close_fds=True)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    p.wait()
    return out.decode("utf-8", "replace").replace("\r\n", "\n")


def chromium_png(page: Path, out: Path, width: int, height: int) -> None:
    exe = shutil.which("chromium") or "/usr/bin/chromium"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([exe, *FLAGS, f"--user-data-dir={profile}", f"--screenshot={out}",
                        f"--window-size={width},{height}", page.as_uri()],
                       check=True, capture_output=True, timeout=120)


def table_png(out: Path, lines: int, cmd: list[str], title: str) -> None:
    from rich.console import Console
    from rich.text import Text

    text = run_in_pty(cmd)
    head = "\n".join(text.splitlines()[:lines])
    con = Console(record=True, width=80, force_terminal=True, color_system="truecolor",
                  file=open(os.devnull, "w"))
    con.print(Text.from_ansi(head))
    svg = con.export_svg(title=title)
    w, h = (float(v) for v in re.search(r'viewBox="0 0 ([\d.]+) ([\d.]+)"', svg).groups())
    with tempfile.TemporaryDirectory() as d:
        page = Path(d) / "t.svg"
        page.write_text(svg)
        chromium_png(page, out, int(w) + 1, int(h) + 1)


def main(argv: list[str]) -> None:
    kind, out = argv[0], Path(argv[1]).resolve()
    if kind == "table":
        lines, cmd = int(argv[2]), argv[argv.index("--") + 1:]
        table_png(out, lines, cmd, title=" ".join(Path(cmd[0]).name if i == 0 else a
                                                  for i, a in enumerate(cmd)))
    elif kind == "page":
        chromium_png(Path(argv[2]).resolve(), out, 1200, int(argv[3]) if len(argv) > 3 else 2400)
    else:
        raise SystemExit(f"unknown kind {kind!r}: table or page")


if __name__ == "__main__":
    main(sys.argv[1:])
