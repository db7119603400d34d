"""A driver for lark's LALR tables that builds the caller's values as it reduces.

lark builds a parse tree (with positions propagated through every rule) that the caller then
walks again; at some tens of microseconds a token that is most of a big file's parse. This
driver runs the same tables and the same lexer pattern as the lark parser it is made from, and
calls a builder per rule, once, with the rule's children as lark would give them (anonymous
tokens filtered out, `[x]` placeholders as None, `_rule`s inlined, `?rule`s with one child
replaced by it) and the extent lark's propagated positions would give the node: from the start
of its first child's container to the end of its last one's (a container includes what an
inlined `?rule` dropped, e.g. the parentheses of `(x)`). Chains of one-child `?rule`s — most of
the reductions of an expression grammar — only change the state.

Syntax errors are lark's exceptions, made as lark makes them (UnexpectedToken with the parser's
state and an interactive parser for `accepts`, UnexpectedCharacters), so what is reported from
them is the same. The tokens are counted and the nesting of brackets followed here (guard.py).
"""
from __future__ import annotations


from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedToken
from lark.lexer import LexerThread, UnlessCallback, _regexp_has_newline
from lark.parsers.lalr_analysis import Shift
from lark.parsers.lalr_interactive_parser import InteractiveParser
from lark.parsers.lalr_parser_state import ParseConf, ParserState

from .. import gcpause
from . import guard
from .guard import DEPTH, TOKENS_HELP, TooBig

_END = "$END"
# how a rule's reduction is made (Rule.how)
_UNIT, _EXPAND, _INLINE, _BUILD = range(4)


class Rule:
    """One rule of the tables: its length, its left side, how its value is made, and which of
    its children the value is made of (lark's child filter: index, inlined, Nones before it,
    is a token)."""

    __slots__ = ("size", "origin", "how", "include", "nones_after", "name")

    def __init__(self, rule, names):
        exp = rule.expansion
        self.size, self.origin = len(exp), rule.origin.name
        opts = rule.options
        if opts.empty_indices:
            s = "".join(str(int(b)) for b in opts.empty_indices)
            empty = [len(ones) for ones in s.split("0")]
        else:
            empty = [0] * (len(exp) + 1)
        include, nones = [], 0
        for i, sym in enumerate(exp):
            nones += empty[i]
            if opts.keep_all_tokens or not (sym.is_term and sym.filter_out):
                inline = not sym.is_term and sym.name.startswith("_")
                include.append((i, inline, nones, sym.is_term))
                nones = 0
        self.include, self.nones_after = tuple(include), nones + empty[len(exp)]
        self.name = name = rule.alias or opts.template_source or rule.origin.name
        if opts.expand1 and not rule.alias and len(include) == 1 and not include[0][1] \
                and not include[0][2] and not self.nones_after:
            if include[0][3]:
                raise ValueError(f"{name}: a `?rule` of one token is not supported")
            self.how = _UNIT if self.size == 1 else _EXPAND
        elif name.startswith("_"):
            self.how = _INLINE
        else:
            self.how = _BUILD
            if name not in names:
                raise KeyError(f"no builder for the rule {name}")


class Tables:
    """What the driver needs of a lark.Lark(parser="lalr", lexer="basic"), in plain lists and
    dicts, for builders of the rules named `names` (parse's `builders`)."""

    def __init__(self, parser, names):
        frontend = parser.parser
        lexer = frontend.lexer
        lexer = getattr(lexer, "lexer", lexer)  # a PostLexConnector's own lexer
        scanner = lexer.scanner
        if len(scanner._mres) != 1:
            raise ValueError("the lexer's pattern is not one expression")
        self.pattern = scanner._mres[0]
        self.ignore = frozenset(lexer.ignore_types)
        self.newline = frozenset(t.name for t in lexer.terminals
                                 if _regexp_has_newline(t.pattern.to_regexp()))
        self.allowed = scanner.allowed_types - lexer.ignore_types
        self.retype = {}
        for typ, cb in lexer.callback.items():
            if not isinstance(cb, UnlessCallback) or typ in self.ignore:
                raise ValueError(f"unsupported lexer callback on {typ}")
            self.retype[typ] = cb.scanner
        self.lexer = lexer
        self.terminals_by_name = lexer.terminals_by_name

        lalr = frontend.parser
        table = lalr._parse_table
        self.lark_parser = lalr.parser
        self.parse_conf = ParseConf(table, {}, "start")
        self.start_state = table.start_states["start"]
        self.end_state = table.end_states["start"]
        n = max(table.states) + 1
        rules = list(parser.rules)
        index = {r: k for k, r in enumerate(rules)}
        self.rules = [Rule(r, names) for r in rules]
        self.actions = [dict() for _ in range(n)]  # state -> {terminal: shift to s >= 0 or ~rule}
        self.gotos = [dict() for _ in range(n)]  # state -> {rule origin: state}
        for state, acts in table.states.items():
            for sym, (action, arg) in acts.items():
                if action is Shift:
                    (self.actions if sym.isupper() else self.gotos)[state][sym] = arg
                elif self.rules[index[arg]].how == _UNIT:
                    self.actions[state][sym] = {}  # below -> the state after the chain (chain)
                else:
                    self.actions[state][sym] = ~index[arg]
        self._reduce = {(s, sym): index[arg] for s, acts in table.states.items()
                        for sym, (action, arg) in acts.items() if action is not Shift}

    def chain(self, below: int, state: int, typ: str) -> int:
        """The state a chain of one-child `?rule`s leads to from `state` (over `below`) before
        the terminal `typ`: the reductions lark would make one by one, which change nothing
        but the state on top."""
        while True:
            state = self.gotos[below][self.rules[self._reduce[state, typ]].origin]
            if typ == _END and state == self.end_state:
                return state
            a = self.actions[state].get(typ)
            if type(a) is not dict:
                return state

    # ------------------------------------------------------------------ errors, as lark's
    def _state(self, states):
        return ParserState(self.parse_conf, LexerThread(self.lexer, None), list(states),
                           [None] * (len(states) - 1))

    def unexpected_token(self, states, token):
        state = self._state(states)
        expected = {s for s in self.parse_conf.states[states[-1]] if s.isupper()}
        exc = UnexpectedToken(token, expected, state=state)
        exc.interactive_parser = InteractiveParser(self.lark_parser, state, state.lexer)
        return exc

    def unexpected_characters(self, states, text, pos, line, col, last):
        state = self._state(states)
        exc = UnexpectedCharacters(text, pos, line, col, allowed=self.allowed or {"<END-OF-FILE>"},
                                   token_history=last and [last], state=state,
                                   terminals_by_name=self.terminals_by_name)
        exc.interactive_parser = InteractiveParser(self.lark_parser, state, state.lexer)
        return exc


def _token(typ, entry) -> Token:
    value, start, end, line, col = entry
    nl = value.count("\n")
    end_col = (len(value) - value.rindex("\n")) if nl else col + len(value)
    return Token(typ, value, start, line, col, line + nl, end_col, end)


def parse(tables: Tables, text: str, builders: dict):
    """The value `builders` make of `text` (that of its `start` rule); lark's UnexpectedInput
    for a syntax error, TooBig past a limit of guard.py. `builders` maps the name of each rule
    (its alias, or its own name) to a function build(first, last, children): first and last are
    the entries (value, start, end, line, column) of the rule's first and last children that
    have positions (None for an empty rule), children its values as lark gives them, with a
    token as its entry. Python's cyclic garbage collector is paused meanwhile: a parse makes no
    cycles, and the collector's passes over the growing tree would cost a third of its time."""
    with gcpause.paused():
        return _parse(tables, text, builders)


def _parse(tables: Tables, text: str, builders: dict):
    actions, gotos, end_state = tables.actions, tables.gotos, tables.end_state
    ignore, newline, retype = tables.ignore, tables.newline, tables.retype
    special = newline | set(retype) | set(DEPTH)  # the terminals the lexer looks at twice
    rules = [(r.size, r.origin, builders[r.name] if r.how == _BUILD else r.how, r.include,
              r.nones_after) for r in tables.rules]
    max_tokens, max_nesting = guard.MAX_TOKENS, guard.MAX_NESTING
    retyped: dict = {}
    states = [tables.start_state]
    values: list = []
    pos = count = depth = 0
    line, line_start = 1, 0
    last = last_typ = None  # the last token lexed: its entry and type
    typ = None
    matches = tables.pattern.finditer(text)
    while typ != _END:
        # ---------------------------------------------------------------- the next token
        entry = None
        for m in matches:
            start, end = m.span()
            if start != pos:
                break  # nothing matches at pos
            pos = end
            typ = m.lastgroup
            if typ in ignore:
                if typ in newline:
                    nl = text.count("\n", start, end)
                    if nl:
                        line += nl
                        line_start = text.rindex("\n", start, end) + 1
                continue
            value = m.group()
            entry = (value, start, end, line, start - line_start + 1)
            count += 1
            if typ in special:
                if typ in retype:
                    t = retyped.get(value)
                    if t is None:
                        t = retyped[value] = retype[typ].fullmatch(value) or typ
                    typ = t
                if typ in newline:
                    nl = value.count("\n")
                    if nl:
                        line += nl
                        line_start = start + value.rindex("\n") + 1
                step = DEPTH.get(typ)
                if step is not None:
                    depth = max(0, depth + step)
                    if depth > max_nesting and count <= max_tokens:
                        raise TooBig(_token(typ, entry), f"`{value}` opens a bracket nested "
                                     f"more than {max_nesting} deep")
            if count > max_tokens:
                raise TooBig(_token(typ, entry), f"the file has more than {max_tokens} tokens",
                             TOKENS_HELP)
            break
        if entry is None:
            if pos < len(text):
                raise tables.unexpected_characters(states, text, pos, line, pos - line_start + 1,
                                                   last and _token(last_typ, last))
            typ = _END
            tok = (Token.new_borrow_pos(_END, "", _token(last_typ, last)) if last
                   else Token(_END, "", 0, 1, 1))
            entry = ("", tok.start_pos, tok.end_pos, tok.line, tok.column)
        last, last_typ = entry, typ
        # ---------------------------------------------------------------- shift or reduce
        while True:
            a = actions[states[-1]].get(typ)
            if a is None:
                raise tables.unexpected_token(states, tok if typ == _END else _token(typ, entry))
            if type(a) is dict:  # one-child `?rule`s: only the state on top changes
                below = states[-2]
                s = a.get(below)
                if s is None:
                    s = a[below] = tables.chain(below, states[-1], typ)
                states[-1] = s
                if s == end_state and typ == _END:
                    return values[-1][0]
                continue
            if a >= 0:
                states.append(a)
                values.append(entry)
                break
            size, origin, how, include, nones_after = rules[~a]
            if size:
                raw = values[-size:]
                del values[-size:]
                del states[-size:]
                first = raw[0]
                if first[1] is None:
                    first = next((e for e in raw if e[1] is not None), None)
                last_ = raw[-1]
                if last_[1] is None:
                    last_ = next((e for e in reversed(raw) if e[1] is not None), None)
            else:
                raw = first = last_ = None
            kids: list = []
            for i, inline, nones, is_term in include:
                if nones:
                    kids += [None] * nones
                if inline:
                    if kids:
                        kids += raw[i][0]
                    else:
                        kids = raw[i][0]  # left recursion: the list grows in place
                else:
                    kids.append(raw[i] if is_term else raw[i][0])
            if nones_after:
                kids += [None] * nones_after
            if how == _EXPAND:
                value = kids[0]
            elif how == _INLINE:
                value = kids
            else:
                value = how(first, last_, kids)
            if first is None:
                values.append((value, None, None, None, None))
            else:
                values.append((value, first[1], last_[2], first[3], first[4]))
            s = gotos[states[-1]][origin]
            states.append(s)
            if s == end_state and typ == _END:
                return value
    raise AssertionError("unreachable")
