"""Generic traversal of syntax trees (iterative, so deep trees cannot exhaust the stack)."""

from __future__ import annotations

from collections.abc import Iterator

from rotcal import ast


def children(node: ast.Node) -> Iterator[ast.Node]:
    """The nodes directly inside `node`, in field order."""
    for name in type(node).model_fields:
        if name == "span":
            continue
        value = getattr(node, name)
        if isinstance(value, ast.Node):
            yield value
        elif isinstance(value, tuple):
            for item in value:
                if isinstance(item, ast.Node):
                    yield item


def descendants(node: ast.Node) -> Iterator[ast.Node]:
    """`node` and every node inside it, depth first."""
    stack = [node]
    while stack:
        current = stack.pop()
        yield current
        stack.extend(reversed(list(children(current))))


def names_read(nodes: tuple[ast.Node, ...]) -> set[str]:
    """Every variable name an expression anywhere in `nodes` reads."""
    return {n.id for root in nodes for n in descendants(root) if isinstance(n, ast.Name)}


def calls_in(node: ast.Node) -> list[ast.Call]:
    return [n for n in descendants(node) if isinstance(n, ast.Call)]
