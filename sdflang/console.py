"""What the command line writes on stderr: diagnostics (in colour on a terminal), usage errors in
the same form, notes of what is happening, and the progress line of a render.

Colour only where stderr is a terminal and $NO_COLOR is unset or empty (no-color.org);
`--quiet` keeps everything but errors and warnings off stderr.
"""
from __future__ import annotations

import os
import re
import sys
import time

from . import diagnostics as dg

_RESET = "\x1b[0m"
_STYLE = {"error": "\x1b[1;31m", "warning": "\x1b[1;33m", "caret": "\x1b[1;31m",
          "help": "\x1b[1;36m", "gutter": "\x1b[1;34m", "bold": "\x1b[1m"}


def color_on(stream=None) -> bool:
    """Whether to colour what goes to `stream` (stderr by default)."""
    if os.environ.get("NO_COLOR"):
        return False
    return _isatty(stream or sys.stderr)


_HEAD = re.compile(r"^(.*?)(error|warning)(\[[EW]\d+\])?(:)(.*)$")
_SOURCE = re.compile(r"^(  \s*\d* \| )(.*)$")
_CARET = re.compile(r"^(  \s* \| )(\s*)(\^+)$")
_HELP = re.compile(r"^(  \s*= )(help:)(.*)$")


def paint(text: str) -> str:
    """A rendered diagnostic (diagnostics.render) in terminal colours: the severity, the
    gutter, the carets, the help."""
    out = []
    for i, line in enumerate(text.split("\n")):
        s = _STYLE
        if i == 0 and (m := _HEAD.match(line)):
            where, sev, code, colon, msg = m.groups()
            out.append(f"{s['bold']}{where}{_RESET}{s[sev]}{sev}{code or ''}{_RESET}"
                       f"{s['bold']}{colon}{msg}{_RESET}")
        elif m := _CARET.match(line):
            out.append(f"{s['gutter']}{m[1]}{_RESET}{m[2]}{s['caret']}{m[3]}{_RESET}")
        elif m := _HELP.match(line):
            out.append(f"{s['gutter']}{m[1]}{_RESET}{s['help']}{m[2]}{_RESET}{m[3]}")
        elif m := _SOURCE.match(line):
            out.append(f"{s['gutter']}{m[1]}{_RESET}{m[2]}")
        else:
            out.append(line)
    return "\n".join(out)


class Console:
    """stderr of one command: diagnostics, notes and the progress line."""

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.color = color_on(self.stream)
        self.tty = _isatty(self.stream)
        self._line = False  # a progress line is on the screen

    def write(self, text: str) -> None:
        self.clear_line()
        self.stream.write(text + "\n")
        self.stream.flush()

    def diagnostic(self, d: dg.Diagnostic) -> None:
        """Errors and warnings are written even when quiet."""
        text = dg.render(d)
        self.write(paint(text) if self.color else text)

    def usage_error(self, message: str, help: str | None = None) -> None:
        self.diagnostic(dg.UsageErr(None, message, help=help))

    def note(self, text: str) -> None:
        """What is happening (a build, the file written): not when quiet. Non-printable
        characters (of a file name) are escaped, as in diagnostics."""
        if not self.quiet:
            self.write(dg.printable(text))

    def status(self, text: str) -> None:
        """The one progress line, rewritten in place (terminals only)."""
        if self.quiet or not self.tty:
            return
        self.stream.write("\r" + dg.printable(text) + "\x1b[K")
        self.stream.flush()
        self._line = True

    def clear_line(self) -> None:
        if self._line:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._line = False


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class Progress:
    """A render's progress for the runtime (opencl/runtime.render): `building(text)` is said at
    once, terminal or not; `progress(done, total)` (samples) shows, on a terminal once the
    render has taken a second, the share done and the time left (from the rate since the first
    tile, which also pays for PoCL's code generation); `close()` clears the line."""

    SHOW_AFTER_S = 1.0

    def __init__(self, console: Console, verb: str = "rendering"):
        self.console = console
        self.verb = verb  # what the line says is happening: rendering, baking
        self.start = time.perf_counter()
        self.first: tuple | None = None  # (time, done) at the first tile

    def building(self, text: str) -> None:
        self.console.note(f"sdflang: {text}…")

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if self.first is None:
            self.first = (now, done)
        if now - self.start < self.SHOW_AFTER_S or done >= total:
            return
        self.console.status(progress_text(done, total, self.first, now, self.verb))

    def close(self) -> None:
        self.console.clear_line()


class Phases:
    """The progress line of a job that knows only its share done (a mesh's or contour's
    phases): `meshing  60%` on a terminal once it has taken a second, as Progress."""

    SHOW_AFTER_S = Progress.SHOW_AFTER_S

    def __init__(self, console: Console, verb: str):
        self.console, self.verb = console, verb
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if time.perf_counter() - self.start >= self.SHOW_AFTER_S and done < total:
            self.console.status(f"{self.verb} {100 * done / total:3.0f}%")

    def close(self) -> None:
        self.console.clear_line()


def progress_text(done: int, total: int, first: tuple, now: float,
                  verb: str = "rendering") -> str:
    """`rendering  42% (1.5 of 3.7 M samples), 3 s left` (no estimate before a second tile)."""
    t0, d0 = first
    left = ""
    if done > d0 and now > t0:
        secs = (now - t0) / (done - d0) * (total - done)
        left = f", {secs:.0f} s left" if secs >= 1.5 else ", 1 s left"
    return f"{verb} {100 * done / total:3.0f}% ({_count(done, total)} samples){left}"


def _count(done: int, total: int) -> str:
    if total >= 1_000_000:
        return f"{done / 1e6:.1f} of {total / 1e6:.1f} M"
    return f"{done:,} of {total:,}"
