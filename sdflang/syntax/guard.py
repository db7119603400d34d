"""The syntactic limits: the tokens of a file and the nesting of its brackets.

Parsing costs some tens of microseconds a token, so the cap on tokens is what bounds the time and
memory of a parse; it is checked first by `past_limit`, a count made by one regular expression
(a fraction of a second for a file far past the cap), and again, exactly, by the parser (lalr.py) as
it lexes, which also follows the nesting of brackets and stops the parse
at the opening that goes too deep (the nesting bounds the depth of everything built from it)."""
from __future__ import annotations

import itertools
import re

MAX_TOKENS = 500_000
MAX_NESTING = 256

# a token of grammar/sdf.lark after any spaces and comments (an unclosed comment or string is one
# token: the parser reports it); the last match may be spaces and comments alone
_TOKEN = re.compile(r"""
    (?:\s++|//[^\n]*+|/\*[^*]*+\*++(?:[^/*][^*]*+\*++)*+/)*+
    (?P<token>[A-Za-z_][A-Za-z0-9_]*+
      |(?:\d+\.(?!\.)\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?
      |"[^"\n]*+"?
      |/\*[\s\S]*+
      |\.\.|\|\||&&|[<>=!]=
      |\S)?
""", re.VERBOSE)

# the brackets, as the parser's terminals: +1 opens, -1 closes
DEPTH = {"LPAR": 1, "LSQB": 1, "LBRACE": 1, "RPAR": -1, "RSQB": -1, "RBRACE": -1}
TOKENS_HELP = "split it into files that `import` each other, or use a `for` loop"


def past_limit(text: str) -> tuple[int, int] | None:
    """The offsets of the first token past MAX_TOKENS, or None when the text has no more."""
    for m in itertools.islice(_TOKEN.finditer(text), MAX_TOKENS, MAX_TOKENS + 1):
        if m.group("token") is not None:
            return m.start("token"), m.end("token")
    return None


class TooBig(Exception):
    """A syntactic limit was reached at `token` (its offsets relative to the text parsed)."""

    def __init__(self, token, message: str, help: str | None = None):
        super().__init__(message)
        self.token, self.message, self.help = token, message, help
