"""AST -> IR: scopes, `let`/`param`/`def`/`for`/`import`, compile-time evaluation, checking.

Everything not depending on a `param` is evaluated here; param-dependent numbers stay symbolic
(`ir.Sym`) and become run-time arithmetic. Each statement is elaborated on its own: an error is
recorded and the next statement goes on, so one run reports every independent mistake (a name
whose definition failed is poisoned, and its uses report nothing more).
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

from . import bvh, files, float32, foreign, lower, spec
from . import diagnostics as dg
from .builtins import Bail, RuntimeCheck, bind_call
from .library.deformations import slow_tracing
from .ir import Interner, Sym, eval_sym
from .scene import ParamInfo, Scene
from .settings import Settings, march_warnings
from .shading import MAX_LIGHTS
from .syntax import ast
from .syntax.reader import decode, parse
from .values import (APPLICABLE, BoolV, ChainV, Fault, ListV, MaterialV, ModifierV, Num, OperatorV,
                     ShapeV, call_function, describe, elementwise, sop)

MAX_DEPTH = 256
# one budget of work for the whole scene (every file it imports included), in steps of about
# half a microsecond: each expression evaluated, list item, loop iteration and `def` call is one
# step; a `range` item (a value kept as long as its list: some 180 bytes) is RANGE_ITEM_STEPS; a
# built-in applied (a shape, modifier, operator or material: an IR node made, with its arguments
# bound and checked) is NODE_STEPS; a param-dependent scalar made (a Sym: arithmetic on params,
# kept symbolic and checked again at run time) is SYM_STEPS. Sized so that reaching it takes a few
# seconds, and the benchmark's largest generated scene (20,000 instances, 4 million steps) stays
# inside.
MAX_STEPS = 5_000_000
NODE_STEPS = 25
RANGE_ITEM_STEPS = 4
SYM_STEPS = 10
MAX_ITERATIONS = 100_000
MAX_ERRORS = 20
# names that are both a math function and a modifier (the modifier where something follows)
MODIFIER_FUNCTIONS = {n for n in spec.FUNCTIONS
                      if n in spec.BY_NAME and spec.BY_NAME[n].kind == "modifier"}
# names that are both a math function and a shape (`cross`: the function of two vec3, the 2D
# shape otherwise; their arguments never overlap)
SHAPE_FUNCTIONS = {n for n in spec.FUNCTIONS
                   if n in spec.BY_NAME and spec.BY_NAME[n].kind in ("shape2", "shape3")}
# what an unknown name standing where a shape or a modifier goes may be told it resembles
SHAPE_LIKE = {e.name for e in spec.ENTRIES if e.kind in ("shape3", "shape2", "operator",
                                                         "modifier", "material", "setting")}


class _Poison(Exception):
    """Use of a name whose definition already failed: stop quietly."""


@dataclass
class _Def:
    node: ast.Def
    scope: "Scope"
    file: "FileCtx"

    def __post_init__(self):
        self.names = tuple(p.name for p in self.node.params)


_POISON = object()


class Scope:
    """The names of a file, a block, a loop body or a call. A name found in an enclosing scope
    (or found in none) is remembered here, so that a lookup costs one or two dict probes
    however deeply the scopes nest. That is sound because an enclosing scope gains no names
    while this one is in use: this scope lives within one statement of each enclosing one."""

    __slots__ = ("parent", "names", "spans", "found", "blind")

    def __init__(self, parent: "Scope | None" = None):
        self.parent = parent
        self.names: dict = {}
        self.spans: dict = {}
        self.found: dict = {}  # name -> its binding in an enclosing scope, or None
        # an import here failed before its names were known: unknown names are not reported
        self.blind = False

    def define(self, name: str, binding, span):
        if name in self.names and self.names[name] is not binding:
            first = self.spans.get(name)
            where = f" (at line {first.line})" if first is not None and first.source is span.source \
                else (f" (in {first.source.name})" if first is not None else "")
            raise Bail(dg.Redefinition(span, f"`{name}` is already defined in this scope{where}",
                                       help="use another name, or define it in an inner block"))
        self.names[name] = binding
        self.spans[name] = span

    def lookup(self, name: str):
        names = self.names
        if name in names:
            return names[name]
        found = self.found
        if name in found:
            return found[name]
        binding = None if self.parent is None else self.parent.lookup(name)
        found[name] = binding
        return binding

    def is_blind(self) -> bool:
        s = self
        while s is not None:
            if s.blind:
                return True
            s = s.parent
        return False

    def visible(self):
        s, out = self, set()
        while s is not None:
            out |= set(s.names)
            s = s.parent
        return out


@dataclass
class FileCtx:
    source: dg.Source
    path: Path | None
    iterations: int = 0


class Elaborator:
    def __init__(self, roots: files.ImportRoots | None = None, overlay=None, values=None):
        self.roots = roots  # where imports may be read from (None: the first file's directory)
        # resolved path -> text: files read from here instead of the disk (an editor's unsaved
        # buffers); the import rules (a .sdf file under an allowed directory) still apply
        self.overlay = overlay or {}
        # when a dict: (file name, offset of the name) -> the value of each `let` (a param's
        # ParamInfo) elaborated (what an editor shows on hover); the last one where a def runs it again
        self.values = values
        self.nodes = Interner()
        self.errors: list = []
        self.warnings: list = []
        self.params: dict = {}
        self.param_defaults: dict = {}
        self.checks: list = []
        self.calls: list = []  # (name, call span) of the defs being expanded
        self.settings = Settings()
        self.imports: dict = {}  # resolved path -> Scope
        self.importing: list = []
        self._reported: set = set()
        self.steps = 0
        self._syms_seen = Sym.made  # Syms made before: not this scene's work
        self._stmt_span = None  # the top-level statement being elaborated (where a limit is hit)
        # id(AST node) -> (the node, its value) for number and number-vector literals; holding
        # the node keeps its id from being reused by another while the elaboration runs
        self._literals: dict = {}
        # id -> node of the nodes that stand where a shape or a modifier goes (a shape
        # statement, an item of an application or of a block's head); holding the node keeps
        # its id from being reused
        self._shape_slots: dict = {}

    # ------------------------------------------------------------------ entry
    def program(self, prog: ast.Program, ctx: FileCtx) -> Scene:
        scope = Scope()
        if ctx.path is not None:
            self.importing.append(ctx.path)
        shapes, spans = self.statements(prog.stmts, scope, ctx, top=True)
        for check in self.nodes.checks:  # the lowering's run-time checks, on the defaults now
            self.report(check.diagnose(self.param_defaults))
        if self.errors:
            raise dg.SdfError(self.errors, self.warnings)
        root, dim = None, 3
        if shapes:
            try:
                union = OperatorV(spec.BY_NAME["union"], {}, prog.span)
                s = lower.apply_operator(self.nodes, union, shapes, spans)
                root, dim = bvh.group(s.node, self.nodes), s.dim
            except Bail as b:
                raise dg.SdfError([b.diag], self.warnings) from None
        scene = Scene(root=root, dim=dim, params=dict(self.params), settings=self.settings,
                      checks=tuple(self.checks) + tuple(self.nodes.checks), source=ctx.source,
                      node_count=len(self.nodes), spans=self.nodes.spans,
                      files=(*([ctx.path] if ctx.path is not None else []), *self.imports))
        for w in march_warnings(scene):
            self.warn(w)
        for w in slow_tracing(root, self.nodes.spans, self.param_defaults):
            self.warn(w)
        scene.warnings = tuple(self.warnings)
        return scene

    def fatal(self, diag):
        """A limit was hit: stop elaborating, reporting what was found so far."""
        raise dg.SdfError(self.errors + [diag], self.warnings)

    def warn(self, diag):
        """A warning (dg.Warn): kept, once per place and message, on the Scene."""
        key = (diag.code, diag.message, diag.span and (diag.span.source.name, diag.span.start))
        if key not in self._reported:
            self._reported.add(key)
            self.warnings.append(diag)

    def report(self, diag):
        if diag is None:
            return
        key = (diag.code, diag.message, diag.span and (diag.span.source.name, diag.span.start))
        if key in self._reported:
            return  # the same mistake met again (a loop body, a def called twice)
        self._reported.add(key)
        self.errors.append(diag)
        if len(self.errors) >= MAX_ERRORS:
            raise dg.SdfError(self.errors + [dg.LimitError(
                None, f"stopped after {MAX_ERRORS} errors")], self.warnings)

    # ------------------------------------------------------------------ statements
    def statements(self, stmts, scope: Scope, ctx: FileCtx, top=False, names_only=False):
        shapes, spans = [], []
        for st in stmts:
            if top:
                self._stmt_span = st.span
            try:
                self.statement(st, scope, ctx, top, names_only, shapes, spans)
            except Bail as b:
                self.report(b.diag)
                for name in _defined_names(st):
                    scope.names.setdefault(name, _POISON)
            except _Poison:
                for name in _defined_names(st):
                    scope.names.setdefault(name, _POISON)
        return shapes, spans

    def statement(self, st, scope, ctx, top, names_only, shapes, spans):
        match st:
            # the commonest statement first: a match tries its cases in order
            case ast.ExprStmt(expr=e):
                if names_only:
                    return
                setting = _setting_name(e, scope)
                if setting:
                    if not top:
                        raise Bail(dg.SettingError(e.span, f"`{setting}` is a scene setting; "
                                                   "it may only stand at the top level"))
                    self.setting(setting, e, scope, ctx)
                    return
                self._shape_slots[id(e)] = e
                v = self.expr(e, scope, ctx)
                if not isinstance(v, ShapeV):
                    raise Bail(_not_a_shape(v, e.span))
                shapes.append(v)
                spans.append(e.span)
            case ast.Let(name=name, value=value):
                v = self.expr(value, scope, ctx)
                if self.values is not None and st.name_span is not None:
                    self.values[(ctx.source.name, st.name_span.start)] = v
                scope.define(name, v, st.name_span)
            case ast.Def(name=name):
                scope.define(name, _Def(st, scope, ctx), st.name_span)
            case ast.Param():
                if not top:
                    raise Bail(dg.SettingError(st.span, "a `param` must be at the top level of a file"))
                v = self.param(st, scope, ctx)
                if self.values is not None and st.name_span is not None:
                    self.values[(ctx.source.name, st.name_span.start)] = self.params[st.name]
                scope.define(st.name, v, st.name_span)
            case ast.Import():
                if not top:
                    raise Bail(dg.ImportErr(st.span, "an `import` must be at the top level of a file"))
                self.import_(st, scope, ctx)
            case ast.For():
                if names_only:
                    return
                self.for_(st, scope, ctx, shapes, spans)
            case ast.If():
                if names_only:
                    return
                self.if_(st, scope, ctx, shapes, spans)
            case _:
                raise AssertionError(st)

    def param(self, st: ast.Param, scope, ctx):
        if st.name in self.params:
            raise Bail(dg.Redefinition(st.name_span, f"the param `{st.name}` is defined twice"))
        v = self.expr(st.value, scope, ctx)
        if not isinstance(v, Num):
            raise Bail(dg.TypeErr(st.value.span, f"a param is a number or a vector, not {describe(v)}"))
        if not v.const:
            raise Bail(dg.NotConstant(st.value.span, "the default of a param must be known at "
                                      "compile time"))
        msg = float32.problem(v.c)
        if msg:
            raise Bail(dg.ArithmeticErr(st.value.span, f"the default of `{st.name}` {msg}"))
        lo = hi = None
        if st.lo is not None:
            lo, hi = (self._range_end(x, v, scope, ctx) for x in (st.lo, st.hi))
            if any(a > b for a, b in zip(lo, hi)):
                raise Bail(dg.InvalidValue(st.lo.span, "the range is empty (low > high)"))
            if any(not (a <= x <= b) for a, x, b in zip(lo, v.c, hi)):
                raise Bail(dg.InvalidValue(st.value.span, f"the default of `{st.name}` is outside "
                                           "its range"))
        info = ParamInfo(st.name, tuple(v.c), lo, hi, st.span, ctx.source.name)
        self.params[st.name] = info
        self.param_defaults[st.name] = tuple(v.c)
        return Num(tuple(Sym("param", (st.name, i)) for i in range(v.dim)))

    def _range_end(self, e, v: Num, scope, ctx):
        x = self.expr(e, scope, ctx)
        if not isinstance(x, Num) or x.dim not in (1, v.dim) or not x.const:
            raise Bail(dg.TypeErr(e.span, f"a range end of this param must be a known number"
                                  f"{'' if v.dim == 1 else f' or vec{v.dim}'}"))
        return x.c * v.dim if x.dim == 1 else x.c

    def import_(self, st: ast.Import, scope, ctx):
        base = ctx.path.parent if ctx.path else Path.cwd()
        if self.roots is None:
            self.roots = files.ImportRoots.of(ctx.path)
        try:
            path = files.resolve(base / st.path)
            if path not in self.imports and path not in self.importing:
                data = self._import_bytes(st, path)
        except OSError as e:
            scope.blind = True  # the names it would have brought are unknown
            raise Bail(dg.ImportErr(st.span, f"cannot read `{st.path}`: "
                                    f"{files.error_text(e)}")) from None
        except Bail:
            scope.blind = True
            raise
        if path in self.importing:
            chain = " -> ".join(p.name for p in [*self.importing, path])
            scope.blind = True  # the names it defines are not known yet
            raise Bail(dg.ImportErr(st.span, f"import cycle: {chain}"))
        if path not in self.imports:
            try:
                src = decode(data, _display_path(ctx.source.name, st.path))
                prog = parse(src, cached=True)
            except dg.SdfError as e:
                first = min((d.span for d in e.diagnostics if d.span), key=lambda sp: sp.start,
                            default=None)
                if first is not None and not files.looks_like_scene(first.source.text,
                                                                    first.start):
                    scope.blind = True  # none of it is shown, not even the names it defines
                    raise Bail(dg.ImportErr(st.span, f"`{st.path}` does not look like a scene (its "
                                            f"first statement does not parse, at line "
                                            f"{first.line}, column {first.col}), so none of it "
                                            "is shown")) from None
                for d in e.diagnostics:
                    self.report(d)
                # the names it would have brought are poisoned, so their uses report nothing
                text = data.decode("utf-8", "replace")
                for name in re.findall(r"\b(?:let|def|param)\s+([A-Za-z_]\w*)", text):
                    scope.names.setdefault(name, _POISON)
                raise Bail(dg.ImportErr(st.span, f"`{st.path}` has errors")) from None
            self.importing.append(path)
            try:
                sub = Scope()
                self.statements(prog.stmts, sub, FileCtx(src, path), top=True, names_only=True)
            finally:
                self.importing.pop()
            self.imports[path] = sub
        for name, binding in self.imports[path].names.items():
            scope.define(name, binding, st.span)

    def _import_bytes(self, st: ast.Import, path: Path) -> bytes:
        """The bytes of `path`, which the import `st` names, if the rules let it be read
        (files.py): a regular file (first, so that a device is called one), within the size
        cap, where imports may be read from."""
        if path not in self.overlay:
            try:
                files.check_file(path)
            except files.Refused as e:
                raise Bail(dg.ImportErr(st.span, f"cannot import `{st.path}`: {e.message}")) from None
        try:
            self.roots.check(path, st.path)
        except files.Refused as e:
            raise Bail(dg.ImportErr(st.span, e.message, help=e.help)) from None
        if path in self.overlay:
            return self.overlay[path].encode("utf-8", "surrogatepass")
        try:
            return files.read(path)
        except files.Refused as e:  # it changed since check_file
            raise Bail(dg.ImportErr(st.span, f"cannot import `{st.path}`: {e.message}")) from None

    def for_(self, st: ast.For, scope, ctx, shapes, spans):
        items = self._loop_items(st, scope, ctx)
        for item in items.items:
            var = Scope(scope)
            var.define(st.var, item, st.var_span)
            s, sp = self.statements(st.body, Scope(var), ctx)  # the body may shadow the variable
            shapes.extend(s)
            spans.extend(sp)

    def _loop_items(self, st, scope, ctx) -> ListV:
        """The list a `for` (a statement or a generator of a list, `st`) runs over, its
        iterations counted (towards the file's loop iterations and the steps of expansion)."""
        items = self.expr(st.iterable, scope, ctx)
        if not isinstance(items, ListV):
            raise Bail(dg.TypeErr(st.iterable.span, f"a `for` runs over a list or a range, not "
                                  f"{describe(items)}"))
        ctx.iterations += len(items.items)
        if ctx.iterations > MAX_ITERATIONS:
            self.fatal(dg.LimitError(st.span, f"more than {MAX_ITERATIONS} loop iterations in "
                                     f"this file{self._inside()}"))
        self._count(len(items.items))
        return items

    def _known_condition(self, test, scope, ctx, what: str, hlp: str | None = None) -> bool:
        """The value of the condition `test` of an `if` (a statement or a generator of a list),
        which must be known at compile time."""
        c = self._as_bool(self.expr(test, scope, ctx), test)
        if isinstance(c, Sym):
            names = ", ".join(f"`{n}`" for n in sorted(c.params()))
            raise Bail(dg.NotConstant(test.span, f"the condition of {what} must be known at "
                                      f"compile time, but it depends on the param {names}",
                                      help=hlp))
        return c

    def if_(self, st: ast.If, scope, ctx, shapes, spans):
        while True:  # an `else if` chain, one link after another
            if self._known_condition(st.test, scope, ctx, "an `if`", "to choose a number at "
                                     "run time write `c ? a : b`"):
                branch = st.then
            elif st.other is not None and len(st.other) == 1 and isinstance(st.other[0], ast.If):
                st = st.other[0]
                continue
            else:
                branch = st.other or ()
            s, sp = self.statements(branch, Scope(scope), ctx)
            shapes.extend(s)
            spans.extend(sp)
            return

    def setting(self, name, e, scope, ctx):
        entry = spec.BY_NAME[name]
        if name in self.settings.given and name != "light":
            raise Bail(dg.SettingError(e.span, f"`{name}` is given twice; a scene has one"))
        if name == "light" and len(self.settings.lights) >= MAX_LIGHTS:
            raise Bail(dg.LimitError(e.span, f"a scene has at most {MAX_LIGHTS} lights",
                                     help="the tracer's uniform buffer holds that many"))
        args = e.args if isinstance(e, ast.Call) else ()
        b = self.bind(entry, args, e.span, scope, ctx)
        if name == "camera":
            _check_camera(b, self.param_defaults, self.checks)
        self.settings.apply(b)

    # ------------------------------------------------------------------ expressions
    def expr(self, e, scope: Scope, ctx: FileCtx):
        self.steps += 1
        if self.steps > MAX_STEPS:
            self._over_budget()
        try:
            return _EXPR_HANDLERS[type(e)](self, e, scope, ctx)
        except Fault as f:
            raise Bail(getattr(dg, f.kind)(e.span, f.message, f.help)) from None

    # one method per expression class, found by _EXPR_HANDLERS (a dict: no chain of tests)
    def _number(self, e, scope, ctx):
        found = self._literals.get(id(e))
        if found is not None:
            return found[1]
        v = e.value
        if not math.isfinite(v):
            raise Fault("ArithmeticErr", "this number is too large")
        out = Num((v,))
        self._literals[id(e)] = (e, out)
        return out

    def _bool(self, e, scope, ctx):
        return BoolV(e.value)

    def _name(self, e, scope, ctx):
        binding = scope.lookup(e.id)
        if binding is not None and binding is not _POISON and not isinstance(binding, _Def):
            return binding  # a name for a value, the commonest (what `call` would return)
        return self.call(e.id, (), e, scope, ctx)

    def _call(self, e, scope, ctx):
        if not isinstance(e.func, ast.Name):
            raise Fault("TypeErr", "only a name can be called")
        return self.call(e.func.id, e.args, e, scope, ctx)

    def _vector(self, e, scope, ctx):
        found = self._literals.get(id(e))
        if found is not None:  # a vector of number literals, met before (a loop body)
            return found[1]
        items = e.items
        if len(items) > 3:
            raise Fault("TypeErr", f"a vector has 2 or 3 components, not {len(items)}")
        comps = []
        literal = True
        for it in items:
            v = self.expr(it, scope, ctx)
            if not isinstance(v, Num) or len(v.c) != 1:
                raise Bail(dg.TypeErr(it.span, f"a vector component must be a number, "
                                      f"not {describe(v)}"))
            comps.append(v.c[0])
            literal = literal and type(it) is ast.Number
        out = Num(tuple(comps))
        if literal:
            self._literals[id(e)] = (e, out)
        return out

    def _list(self, e, scope, ctx):
        items = e.items
        for it in items:
            if type(it) is ast.ListFor or type(it) is ast.ListIf:
                break
        else:  # no generator: the commonest list
            self._count(len(items))
            return ListV(tuple(self.expr(it, scope, ctx) for it in items))
        out: list = []
        for it in items:
            self._generate(it, scope, ctx, out)
        return ListV(tuple(out))

    def _generate(self, it, scope, ctx, out: list):
        """Append the items the list item `it` makes: an expression's value, or those of a
        generator (`for …`, `if (…) …`), each a step of expansion as a loop's iteration is."""
        t = type(it)
        if t is ast.ListFor:
            for item in self._loop_items(it, scope, ctx).items:
                var = Scope(scope)
                var.define(it.var, item, it.var_span)
                self._generate(it.body, var, ctx, out)
        elif t is ast.ListIf:
            if self._known_condition(it.test, scope, ctx, "an `if` in a list"):
                self._generate(it.body, scope, ctx, out)
        else:
            self._count()
            out.append(self.expr(it, scope, ctx))

    def _index(self, e, scope, ctx):
        v = self.expr(e.obj, scope, ctx)
        if isinstance(v, ListV):
            items, what, unit = v.items, "the list", "item"
        elif isinstance(v, Num) and v.dim > 1:
            items, what, unit = v.c, f"the vec{v.dim}", "component"
        else:
            raise Bail(dg.TypeErr(e.obj.span, f"only a list or a vector can be indexed, not "
                                  f"{describe(v)}"))
        i = self.expr(e.index, scope, ctx)
        x = e.index
        if not isinstance(i, Num) or i.dim != 1:
            raise Bail(dg.TypeErr(x.span, f"an index must be a number, not {describe(i)}"))
        if not i.const:
            names = ", ".join(f"`{n}`" for n in sorted(i.params()))
            raise Bail(dg.NotConstant(x.span, f"an index must be known at compile time, but it "
                                      f"depends on the param {names}"))
        k = i.c[0]
        if k != math.floor(k):
            raise Bail(dg.InvalidValue(x.span, f"an index must be a whole number, not {k:g}"))
        n = len(items)
        if not 0 <= k < n:
            where = f"{what} is empty" if n == 0 else \
                f"{what} has {n} {unit}{'s' if n != 1 else ''} (indices 0 to {n - 1})"
            raise Bail(dg.InvalidValue(x.span, f"the index {k:g} is out of range: {where}",
                                       help="indices count from 0 and are never negative: the "
                                       "last item is `l[len(l) - 1]`" if k < 0 else None))
        item = items[int(k)]
        return item if isinstance(v, ListV) else Num((item,))

    def _unary(self, e, scope, ctx):
        x = e.operand
        v = self.expr(x, scope, ctx)
        if e.op == "-":
            if not isinstance(v, Num):
                raise Fault("TypeErr", f"cannot negate {describe(v)}")
            return elementwise("neg", v)
        return BoolV(_bool_op("not", self._as_bool(v, x)))

    def _member(self, e, scope, ctx):
        return _swizzle(self.expr(e.obj, scope, ctx), e.name)

    def _application(self, e, scope, ctx):
        items = e.items
        self._shape_slots.update(zip(map(id, items), items))
        values = []
        for it, nxt in zip(items[:-1], items[1:]):
            v = self.applied(it, scope, ctx)
            if not isinstance(v, APPLICABLE):
                raise Bail(_not_applicable(v, it, nxt))
            values.append(v)
        return self.apply_all(items, values + [self.expr(items[-1], scope, ctx)])

    def _block_app(self, e, scope, ctx):
        return self.block_app(e, e.items, e.body, scope, ctx)

    def apply_all(self, items, values):
        acc = values[-1]
        for it, f in zip(reversed(items[:-1]), reversed(values[:-1])):
            acc = lower.apply(self.nodes, f, acc, items[-1].span, it.span, self.warn)
            self._count(NODE_STEPS)
        return acc

    def applied(self, e, scope, ctx):
        """An item applied to what follows it. `round` names both a math function and a
        modifier; standing before a shape or block it is the modifier."""
        name = e.func.id if isinstance(e, ast.Call) and isinstance(e.func, ast.Name) else None
        if name in MODIFIER_FUNCTIONS and scope.lookup(name) is None:
            entry = spec.BY_NAME[name]
            b = self.bind(entry, e.args, e.span, scope, ctx)
            return ModifierV(entry, b.values, e.span, b.spans, b.positional, b.named)
        return self.expr(e, scope, ctx)

    def block_app(self, e, items, body, scope, ctx):
        self._shape_slots.update(zip(map(id, items), items))
        head = self.applied(items[-1], scope, ctx)
        inner = Scope(scope)
        before = len(self.errors)
        shapes, spans = self.statements(body, inner, ctx)
        if not shapes:
            if len(self.errors) > before:
                raise _Poison()
            raise Bail(dg.EmptyBlock(items[-1].span, "this block has no shapes"))
        if isinstance(head, OperatorV):
            result = lower.apply_operator(self.nodes, head, shapes, spans)
        elif isinstance(head, APPLICABLE):
            union = OperatorV(spec.BY_NAME["union"], {}, items[-1].span)
            result = lower.apply(self.nodes, head, lower.apply_operator(self.nodes, union, shapes, spans),
                                 e.span, items[-1].span, self.warn)
        else:
            for it in items[:-1]:  # an unknown name before the head is the mistake to report
                self.applied(it, scope, ctx)  # (Python's `elif c { … }`)
            raise Bail(dg.TypeErr(items[-1].span, f"a block follows an operator or a modifier, "
                                  f"not {describe(head)}"))
        self._count(NODE_STEPS)
        if len(items) == 1:
            return result  # no modifier before the head
        values = [self.applied(it, scope, ctx) for it in items[:-1]] + [result]
        return self.apply_all(tuple(items[:-1]) + (e,), values)

    def binary(self, e: ast.Binary, scope, ctx):
        op = e.op
        if op in ("&&", "||"):
            a = self._as_bool(self.expr(e.left, scope, ctx), e.left, op)
            if not isinstance(a, Sym) and ((op == "&&" and not a) or (op == "||" and a)):
                return BoolV(a)
            b = self._as_bool(self.expr(e.right, scope, ctx), e.right, op)
            return BoolV(_bool_op("and" if op == "&&" else "or", a, b))
        a, b = self.expr(e.left, scope, ctx), self.expr(e.right, scope, ctx)
        compare = _FAST_COMPARE.get(op)
        if compare is not None and type(a) is Num and type(b) is Num:
            ac, bc = a.c, b.c
            if len(ac) == 1 == len(bc) and type(ac[0]) is float and type(bc[0]) is float:
                return BoolV(compare(ac[0], bc[0]))
        fast = _FAST_ARITH.get(op)
        if fast is not None and type(a) is Num and type(b) is Num:
            ac, bc = a.c, b.c
            if len(ac) == 1 == len(bc):
                x, y = ac[0], bc[0]
                if type(x) is float and type(y) is float and (y != 0.0 or op in "+-*"):
                    r = fast(x, y)
                    if math.isfinite(r):
                        return Num((r,))
            elif (len(ac) == len(bc) or len(ac) == 1 or len(bc) == 1) and \
                    _floats(ac) and _floats(bc) and (op in "+-*" or 0.0 not in bc):
                # vectors of numbers known now: one pass (elementwise folds them the same way)
                if len(ac) == 1:
                    r = tuple(fast(ac[0], y) for y in bc)
                elif len(bc) == 1:
                    r = tuple(fast(x, bc[0]) for x in ac)
                else:
                    r = tuple(map(fast, ac, bc))
                if all(map(math.isfinite, r)):
                    return Num(r)
        if op == "+" and isinstance(a, ListV) and isinstance(b, ListV):
            self._count(len(a.items) + len(b.items))  # a list item made, each
            return ListV(a.items + b.items)
        if isinstance(a, ListV) != isinstance(b, ListV) and op == "+":
            bad, other = (e.right, b) if isinstance(a, ListV) else (e.left, a)
            raise Bail(dg.TypeErr(bad.span, f"`+` joins two lists, not a list and {describe(other)}",
                                  help="a list of one item is written `[x]`"))
        if not isinstance(a, Num) or not isinstance(b, Num):
            bad = e.left if not isinstance(a, Num) else e.right
            shapes = isinstance(a, ShapeV) and isinstance(b, ShapeV)
            raise Bail(dg.TypeErr(bad.span, f"`{op}` works on numbers and vectors, not on "
                                  f"{describe(a if bad is e.left else b)}",
                                  help=foreign.shape_operator_help(op) if shapes else None))
        if op in ("<", "<=", ">", ">=", "==", "!="):
            if a.dim != 1 or b.dim != 1:
                raise Fault("TypeErr", f"`{op}` compares numbers, not {describe(a)} and {describe(b)}")
            r = sop(_COMPARE_OPS[op], a.c[0], b.c[0])
            return BoolV(r if isinstance(r, Sym) else bool(r))
        name = _ARITH_OPS[op]
        try:
            return elementwise(name, a, b, what=f"`{op}`")
        except Fault as f:
            if f.message == "division by zero" and name == "mod":
                f.message = "`%` by zero"
            raise

    def _as_bool(self, v, e, op=None):
        if not isinstance(v, BoolV):
            raise Bail(dg.TypeErr(e.span, f"expected a condition (true or false), not {describe(v)}",
                                  help=foreign.shape_operator_help(op)
                                  if op and isinstance(v, ShapeV) else None))
        return v.v

    def cond(self, e: ast.Cond, scope, ctx):
        c = self._as_bool(self.expr(e.test, scope, ctx), e.test)
        if not isinstance(c, Sym):
            return self.expr(e.then if c else e.other, scope, ctx)
        a, b = self.expr(e.then, scope, ctx), self.expr(e.other, scope, ctx)
        names = ", ".join(f"`{n}`" for n in sorted(c.params()))
        if isinstance(a, Num) and isinstance(b, Num):
            if a.dim != b.dim:
                raise Fault("TypeErr", f"both sides of `?:` must have the same type, not "
                            f"{describe(a)} and {describe(b)}")
            return Num(tuple(sop("select", c, x, y) for x, y in zip(a.c, b.c)))
        if isinstance(a, BoolV) and isinstance(b, BoolV):
            return BoolV(sop("select", c, *(x.v if isinstance(x.v, Sym) else float(x.v) for x in (a, b))))
        what = "shapes" if isinstance(a, ShapeV) and isinstance(b, ShapeV) else \
            f"{describe(a)} and {describe(b)}"
        raise Bail(dg.NotConstant(e.test.span, f"a condition that selects between {what} must "
                                  f"be known at compile time, but it depends on the param {names}"))

    # ------------------------------------------------------------------ calls
    def call(self, name, args, e, scope: Scope, ctx):
        binding = scope.lookup(name)
        if binding is _POISON:
            raise _Poison()
        if binding is not None:
            if isinstance(binding, _Def):
                return self.call_def(binding, args, e, scope, ctx)
            if args or isinstance(e, ast.Call):
                raise Bail(dg.TypeErr(e.span, f"`{name}` is {describe(binding)}, not a function"))
            return binding
        if name in spec.CONSTANTS:
            if isinstance(e, ast.Call):
                raise Bail(dg.TypeErr(e.span, f"`{name}` is a number, not a function"))
            return Num((spec.CONSTANTS[name],))
        if name in spec.FUNCTIONS and not (name in SHAPE_FUNCTIONS
                                           and self._shape_call(args, e, scope, ctx)):
            return self.call_function(name, args, e, scope, ctx)
        entry = spec.BY_NAME.get(name)
        if entry is None and scope.is_blind():
            raise _Poison()  # it may be a name of the import that failed
        if entry is None:
            raise Bail(dg.UnknownName(_name_span(e), f"unknown name `{name}`",
                                      help=self._unknown_help(name, e, scope)))
        if entry.kind == "setting":
            raise Bail(dg.SettingError(e.span, f"`{name}` is a scene setting; it may only stand "
                                       "at the top level as a statement of its own"))
        b = self.bind(entry, args, e.span, scope, ctx)
        self._count(NODE_STEPS)
        if entry.kind in ("shape3", "shape2"):
            return lower.shape(self.nodes, b)
        if entry.kind == "operator":
            return OperatorV(entry, b.values, e.span)
        if entry.kind == "modifier":
            return ModifierV(entry, b.values, e.span, b.spans, b.positional, b.named)
        if entry.kind == "material":
            return lower.material(self.nodes, b)
        if entry.kind == "texture":
            return lower.texture(self.nodes, b)
        raise AssertionError(entry.kind)

    def _unknown_help(self, name, e, scope) -> str | None:
        """Help for an unknown name: what another tool's name is here, else the most similar
        name (only shapes, modifiers and the like where a shape or a modifier goes)."""
        found = foreign.name_help(name)
        if found:
            return found
        if id(e) in self._shape_slots:
            visible = {n for n in scope.visible() if _shape_like(scope.lookup(n))}
            hint = dg.similar(name, visible | SHAPE_LIKE)
        else:
            hint = dg.similar(name, scope.visible() | set(spec.all_names()))
        if hint in spec.SHAPES:
            return f"there is a shape with a similar name: `{hint}`"
        return f"did you mean `{hint}`?" if hint else None

    def bind(self, entry, args, span, scope, ctx):
        return bind_call(entry, args, span, lambda n: self.expr(n, scope, ctx),
                         self.param_defaults, self.checks)

    def _shape_call(self, args, e, scope, ctx) -> bool:
        """Whether a call of a name that is both a math function of two vec3 and a shape
        (`cross`) is the shape's: unless it has two arguments by position, the first a vec3."""
        if not isinstance(e, ast.Call) or len(args) != 2 or any(a.name is not None for a in args):
            return True
        first = self.expr(args[0].value, scope, ctx)
        return not (isinstance(first, Num) and first.dim == 3)

    def call_function(self, name, args, e, scope, ctx):
        for a in args:
            if a.name is not None:
                raise Bail(dg.ArgumentError(a.span, f"`{name}` takes no named arguments"))
        values = [self.expr(a.value, scope, ctx) for a in args]
        if name == "range":
            return self.range_(values, args, e)
        if name == "len":
            return self.len_(values, args, e)
        arity = spec.FUNCTIONS[name][0]
        if len(values) != arity:
            raise Bail(dg.ArgumentError(e.span, f"`{name}` takes {arity} argument"
                                        f"{'s' if arity != 1 else ''}, not {len(values)}"))
        for a, v in zip(args, values):
            if not isinstance(v, Num):
                raise Bail(dg.TypeErr(a.value.span, f"`{name}` works on numbers and vectors, "
                                      f"not on {describe(v)}"))
        return call_function(name, values)

    def len_(self, values, args, e):
        if len(values) != 1:
            raise Bail(dg.ArgumentError(e.span, f"`len` takes 1 argument, not {len(values)}"))
        (v,) = values
        if isinstance(v, ListV):
            return Num((float(len(v.items)),))
        if isinstance(v, Num) and v.dim > 1:
            return Num((float(v.dim),))
        raise Bail(dg.TypeErr(args[0].value.span, f"`len` takes a list or a vector, not "
                              f"{describe(v)}"))

    def range_(self, values, args, e):
        if not 1 <= len(values) <= 3:
            raise Bail(dg.ArgumentError(e.span, f"`range` takes 1 to 3 arguments, not {len(values)}"))
        for a, v in zip(args, values):
            if not isinstance(v, Num) or v.dim != 1:
                raise Bail(dg.TypeErr(a.value.span, f"a bound of `range` must be a number, not "
                                      f"{describe(v)}"))
            if not v.const:
                names = ", ".join(f"`{n}`" for n in sorted(v.params()))
                raise Bail(dg.NotConstant(a.value.span, f"a bound of `range` must be known at "
                                          f"compile time, but it depends on the param {names}"))
        nums = [v.c[0] for v in values]
        start, stop, step = (0.0, nums[0], 1.0) if len(nums) == 1 else (*nums[:2], nums[2] if len(nums) == 3 else 1.0)
        if step == 0:
            raise Bail(dg.InvalidValue(args[2].value.span, "the step of `range` must not be 0"))
        # where stop - start overflows (`range(-1e308, 1e308)`), stop/step - start/step does
        # not; a quotient that overflows (`range(0, 1, 1e-320)`) is just too many items
        diff = stop - start
        count = diff / step if math.isfinite(diff) else stop / step - start / step
        if not count <= MAX_ITERATIONS:  # also inf, and the nan of inf - inf
            raise Bail(dg.LimitError(e.span, f"`range` of {_item_count(count)} items is more "
                                     f"than the {MAX_ITERATIONS} loop iterations allowed"))
        n = math.ceil(count) if count > 0 else 0  # not ceil(-inf): a range going away from stop
        self._count(n * RANGE_ITEM_STEPS)
        out = []
        for k in range(n):
            x = start + k * step
            if (step > 0 and x >= stop) or (step < 0 and x <= stop):
                break
            out.append(Num((x,)))
        return ListV(tuple(out))

    def call_def(self, d: _Def, args, e, scope, ctx):
        node = d.node
        if len(self.calls) >= MAX_DEPTH:
            self.fatal(dg.RecursionLimit(e.span, f"the expansion of `{node.name}` is deeper than "
                                         f"{MAX_DEPTH} calls", help="does its recursion end at "
                                         "compile time?"))
        self._count()
        names = d.names
        for a in args:
            if a.name is not None:
                given = self._def_args(node, names, args)
                break
        else:  # every argument by position, the common call
            if len(args) > len(names):
                raise Bail(dg.ArgumentError(args[len(names)].span, f"too many arguments: "
                                            f"`{node.name}` takes {len(names)}"))
            given = dict(zip(names, args))
        # arguments are evaluated where the call is; defaults inside the function's scope
        inner = Scope(d.scope)
        values = {p: self.expr(a.value, scope, ctx) for p, a in given.items()}
        self.calls.append((node.name, e.span))
        try:
            for p in node.params:
                if p.name in values:
                    inner.define(p.name, values[p.name], p.span)
                elif p.default is not None:
                    inner.define(p.name, self.expr(p.default, inner, d.file), p.span)
                else:
                    raise Bail(dg.ArgumentError(e.span, f"missing the argument `{p.name}` of "
                                                f"`{node.name}`"))
            if node.body is not None:
                return self.expr(node.body, inner, d.file)
            before = len(self.errors)
            shapes, spans = self.statements(node.block, inner, d.file)
            if not shapes and len(self.errors) > before:
                raise _Poison()
            if not shapes:
                raise Bail(dg.EmptyBlock(node.name_span, f"the body of `{node.name}` has no shapes"))
            if len(shapes) == 1:
                return shapes[0]  # what the union of one shape is
            union = OperatorV(spec.BY_NAME["union"], {}, node.span)
            return lower.apply_operator(self.nodes, union, shapes, spans)
        finally:
            self.calls.pop()

    @staticmethod
    def _def_args(node: ast.Def, names: tuple, args) -> dict:
        """The arguments of a call of the def `node` (some given by name) by parameter name."""
        given: dict = {}
        for a, b in zip(args, args[1:]):
            if a.name is not None and b.name is None:
                raise Bail(dg.ArgumentError(b.span, "a positional argument cannot follow a named one"))
        positional = [a for a in args if a.name is None]
        if len(positional) > len(names):
            raise Bail(dg.ArgumentError(positional[len(names)].span, f"too many arguments: "
                                        f"`{node.name}` takes {len(names)}"))
        for p, a in zip(names, positional):
            given[p] = a
        for a in args:
            if a.name is None:
                continue
            if a.name not in names:
                hint = dg.similar(a.name, names)
                raise Bail(dg.ArgumentError(a.span, f"`{node.name}` has no parameter `{a.name}`",
                                            help=f"did you mean `{hint}`?" if hint else None))
            if a.name in given:
                raise Bail(dg.ArgumentError(a.span, f"the argument `{a.name}` is given twice"))
            given[a.name] = a
        return given

    def _count(self, n: int = 1):
        """`n` steps of expansion (IR nodes made, shared or not, list or range items, loop
        iterations, a def called): counted before the work is done, so that work shared away by
        hash-consing is still bounded and a limit is met before the work that would pass it; and
        the param-dependent scalars made since the last count."""
        made = Sym.made  # the Syms made since the last count are counted with it
        self.steps += n + SYM_STEPS * (made - self._syms_seen)
        self._syms_seen = made
        if self.steps > MAX_STEPS:
            self._over_budget()

    def _over_budget(self):
        where = self.calls[0][1] if self.calls else self._stmt_span
        self.fatal(dg.LimitError(where, f"the expansion takes more than {MAX_STEPS} steps "
                                 f"(expressions evaluated, IR nodes made, list and range items, "
                                 f"loop iterations, `def` calls){self._inside()}"))

    def _inside(self) -> str:
        return f" (while expanding `{self.calls[-1][0]}`)" if self.calls else ""


# ---------------------------------------------------------------------- helpers
def _item_count(count: float) -> str:
    """The number of items of a `range` too long, as a reader takes it in: `200000`,
    `about 3e+12`, `more than 1e+308`."""
    if not math.isfinite(count):
        return "more than 1e+308"
    if count < 1e9:
        return str(math.ceil(count))
    return f"about {count:.3g}"


def _defined_names(st) -> list[str]:
    if isinstance(st, (ast.Let, ast.Def, ast.Param)):
        return [st.name]
    return []


def _setting_name(e, scope) -> str | None:
    if isinstance(e, ast.Call) and isinstance(e.func, ast.Name):
        name = e.func.id
    elif isinstance(e, ast.Name):
        name = e.id
    else:
        return None
    entry = spec.BY_NAME.get(name)
    if entry is None or entry.kind != "setting" or scope.lookup(name) is not None:
        return None  # a user name shadows the setting
    return name


def _shape_like(binding) -> bool:
    return isinstance(binding, (_Def, ShapeV, *APPLICABLE))


def _name_span(e):
    return e.func.span if isinstance(e, ast.Call) else e.span


def _not_a_shape(v, span):
    if isinstance(v, OperatorV):
        return dg.TypeErr(span, f"`{v.entry.name}` needs its shapes in a block: "
                          f"`{v.entry.name} {{ … }}`")
    if isinstance(v, (ModifierV, ChainV, MaterialV)):
        return dg.TypeErr(span, f"{describe(v)} needs a shape to apply to",
                          help="write it before a shape or a block: `translate(1, 0, 0) sphere;`")
    return dg.TypeErr(span, f"a statement must be a shape, not {describe(v)}")


def _not_applicable(v, item, nxt):
    text = item.span.source.text
    newline = "\n" in text[item.span.end:nxt.span.start]
    if newline or isinstance(v, ShapeV):
        return dg.TypeErr(item.span, f"{describe(v)} cannot be applied to what follows it",
                          help="is a `;` missing after it?")
    return dg.TypeErr(item.span, f"{describe(v)} cannot be applied to anything; only modifiers "
                      "and operators can")


def _display_path(importer: str, relative: str) -> str:
    """How an imported file is named in diagnostics: its path joined to the importing file's
    name as that is shown (so a scene given as `a/b.sdf` reports `a/lib/parts.sdf`)."""
    return os.path.normpath(os.path.join(os.path.dirname(importer), relative))


def _floats(comps) -> bool:
    """Whether every component is a plain number (no Sym)."""
    for x in comps:
        if type(x) is not float:
            return False
    return True


_COMPONENT = {"x": 0, "y": 1, "z": 2}


def _bool_op(op, *args):
    vals = [a if isinstance(a, Sym) else float(a) for a in args]
    r = sop(op, *vals)
    return r if isinstance(r, Sym) else bool(r)


def _swizzle(v, name):
    k = _COMPONENT.get(name)
    if k is not None and type(v) is Num and 1 < len(v.c) > k:  # `.x` of a vector, the commonest
        return Num((v.c[k],))
    if not isinstance(v, Num) or v.dim == 1:
        raise Fault("TypeErr", f"`.{name}` needs a vector, not {describe(v)}")
    if not 1 <= len(name) <= 3 or any(ch not in "xyz"[: v.dim] for ch in name):
        raise Fault("TypeErr", f"{describe(v)} has no component `.{name}`",
                    help=f"its components are {', '.join('.' + c for c in 'xyz'[: v.dim])}")
    return Num(tuple(v.c["xyz".index(ch)] for ch in name))


def camera_problem(a: dict):
    """(argument, message) when the camera's eye, target and up (concrete) give no view, or
    None."""
    eye, target, u = a["eye"], a["target"], a["up"]
    f = [t - e for t, e in zip(target, eye)]
    if not any(f):
        return "target", "is its eye: the camera looks nowhere"
    cr = (f[1] * u[2] - f[2] * u[1], f[2] * u[0] - f[0] * u[2], f[0] * u[1] - f[1] * u[0])
    if max(abs(x) for x in cr) < 1e-12 * max(1.0, max(abs(x) for x in f)):
        return "up", "is parallel to its view direction"
    return None


def _check_camera(b, defaults: dict, runtime_checks: list):
    """The camera's view: now (with the params' defaults), and again when the params are
    set."""
    names = ("eye", "target", "up")
    vals = tuple(b.values[n] for n in names)
    const = all(v.const for v in vals)
    found = camera_problem({n: tuple(float(eval_sym(x, defaults)) for x in v.c)
                            for n, v in zip(names, vals)})
    tail = "" if const else " (with the params' default values)"
    if found and found[0] == "target":
        raise Bail(dg.InvalidValue(b.spans["target"], f"the camera's target is its eye{tail}"))
    if found:
        raise Bail(dg.InvalidValue(b.spans["up"], "the camera's up is parallel to its view "
                                   f"direction{tail}"))
    if const:
        return
    runtime_checks.append(RuntimeCheck(camera_problem, vals, names, "", "camera", b.call_span,
                                       spans=tuple(b.spans[n] for n in names)))


_EXPR_HANDLERS = {
    ast.Number: Elaborator._number, ast.Bool: Elaborator._bool, ast.Name: Elaborator._name,
    ast.Call: Elaborator._call, ast.Vector: Elaborator._vector, ast.ListLit: Elaborator._list,
    ast.Unary: Elaborator._unary, ast.Binary: Elaborator.binary, ast.Cond: Elaborator.cond,
    ast.Member: Elaborator._member, ast.Index: Elaborator._index,
    ast.Application: Elaborator._application,
    ast.BlockApp: Elaborator._block_app,
}

# + - * / of two plain numbers, the commonest expression of a loop body (anything unusual —
# a Sym, a vector, a zero divisor, an overflow — takes the general path and its diagnostics)
_FAST_ARITH = {"+": float.__add__, "-": float.__sub__, "*": float.__mul__, "/": float.__truediv__}
# a comparison of two plain numbers, the commonest test of a recursion's end
_FAST_COMPARE = {"<": float.__lt__, "<=": float.__le__, ">": float.__gt__, ">=": float.__ge__,
                 "==": float.__eq__, "!=": float.__ne__}
_COMPARE_OPS = {"<": "lt", "<=": "le", ">": "gt", ">=": "ge", "==": "eq", "!=": "ne"}
_ARITH_OPS = {"+": "add", "-": "sub", "*": "mul", "/": "div", "%": "mod"}
