"""Reading a report's HTML back: its tags, attributes and text, with the standard parser."""

from __future__ import annotations

from dataclasses import dataclass, field
from html.parser import HTMLParser


@dataclass
class Element:
    tag: str
    attrs: dict[str, str]


@dataclass
class Scan:
    elements: list[Element] = field(default_factory=list)
    text: list[str] = field(default_factory=list)
    script_text: list[str] = field(default_factory=list)

    def all(self, tag: str) -> list[Element]:
        return [e for e in self.elements if e.tag == tag]

    def with_class(self, css: str) -> list[Element]:
        return [e for e in self.elements if css in e.attrs.get("class", "").split()]

    def by_id(self, ident: str) -> Element:
        found = [e for e in self.elements if e.attrs.get("id") == ident]
        assert len(found) == 1, f"{len(found)} elements with id {ident!r}"
        return found[0]

    @property
    def plain_text(self) -> str:
        return "".join(self.text)


class _Parser(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.scan = Scan()
        self._in_script = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.scan.elements.append(Element(tag, {k: v or "" for k, v in attrs}))
        self._in_script = tag == "script"

    def handle_endtag(self, tag: str) -> None:
        if tag == "script":
            self._in_script = False

    def handle_data(self, data: str) -> None:
        (self.scan.script_text if self._in_script else self.scan.text).append(data)


def scan(html: str) -> Scan:
    parser = _Parser()
    parser.feed(html)
    parser.close()
    return parser.scan


def external_references(page: Scan) -> list[str]:
    """Every src/href/xlink:href/action/poster that is neither a data: URI nor a #fragment."""
    bad = []
    for e in page.elements:
        for name in ("src", "href", "xlink:href", "action", "poster", "srcset", "data"):
            value = e.attrs.get(name)
            if value is not None and not (value.startswith("data:") or value.startswith("#")):
                bad.append(f"<{e.tag} {name}={value[:80]!r}>")
        if e.tag in ("link", "iframe", "object", "embed", "base"):
            bad.append(f"<{e.tag}>")
    return bad
