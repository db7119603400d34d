"""The surface syntax: lark grammar -> AST (parser.py), AST node classes (ast.py), AST -> text
(printer.py), text -> formatted text with its comments (format.py)."""
