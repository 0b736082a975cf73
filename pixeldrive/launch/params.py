"""Edit files in the XML "params" format (TORCS and its forks): nested
`<section name=..>` elements holding `<attstr name=.. val=..>` and `<attnum name=.. val=..>`.

Only this format is known here; which file, section and attribute to change comes from a game
profile's `launch.edits`. The prolog (XML declaration, DOCTYPE, leading comments) and the
comments inside are kept, so the game reads the file as it wrote it.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

ATTRIBUTE_TAGS = {"str": "attstr", "num": "attnum"}
_ROOT_START = re.compile(r"<(?![?!])")


class ParamsError(ValueError):
    """A params file that cannot be read or an edit that cannot apply, naming the file."""


@dataclass(frozen=True)
class ParamEdit:
    """One change: set `attribute` of `section` (a "/"-separated path, created if missing) to
    `value`, or with `remove` delete that attribute, or the whole section when `attribute` is
    None."""

    section: str
    attribute: str | None = None
    value: str | None = None
    kind: str = "str"  # "str" (attstr) or "num" (attnum)
    remove: bool = False


class ParamsFile:
    """One params file, parsed; `save()` writes it back with its prolog unchanged."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            text = self.path.read_text(encoding="utf-8", errors="surrogateescape")
        except OSError as exc:
            raise ParamsError(f"{self.path}: cannot read the params file: {exc}") from None
        start = _ROOT_START.search(_strip_prolog_markup(text))
        if start is None:
            raise ParamsError(f"{self.path}: no XML element in the file")
        self._prolog = text[:start.start()]
        parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
        try:
            parser.feed(text[start.start():])
            self.root = parser.close()
        except ET.ParseError as exc:
            raise ParamsError(f"{self.path}: not valid XML: {exc}") from None

    def _find(self, path: str, create: bool) -> ET.Element | None:
        node = self.root
        for name in _split(path) if path.strip("/") else []:
            child = next((c for c in node.findall("section") if c.get("name") == name), None)
            if child is None:
                if not create:
                    return None
                child = ET.SubElement(node, "section", {"name": name})
            node = child
        return node

    def get(self, section: str, attribute: str) -> str | None:
        """The `val` of `attribute` in `section`, or None when either is missing."""
        node = self._find(section, create=False)
        if node is None:
            return None
        for child in node:
            if child.tag in ATTRIBUTE_TAGS.values() and child.get("name") == attribute:
                return child.get("val")
        return None

    def has_section(self, section: str) -> bool:
        return self._find(section, create=False) is not None

    def apply(self, edit: ParamEdit) -> None:
        if edit.kind not in ATTRIBUTE_TAGS:
            raise ParamsError(f"{self.path}: attribute kind must be one of "
                              f"{sorted(ATTRIBUTE_TAGS)}, got {edit.kind!r}")
        if edit.remove:
            self._remove(edit)
            return
        if edit.attribute is None or edit.value is None:
            raise ParamsError(f"{self.path}: setting a value in section {edit.section!r} "
                              f"needs an attribute and a value")
        node = self._find(edit.section, create=True)
        assert node is not None
        tag = ATTRIBUTE_TAGS[edit.kind]
        for child in list(node):
            if child.tag in ATTRIBUTE_TAGS.values() and child.get("name") == edit.attribute:
                if child.tag == tag:
                    child.set("val", edit.value)
                    return
                node.remove(child)  # same name, other kind: the new kind replaces it
        # Attributes before subsections, the way the game writes its files.
        index = next((i for i, c in enumerate(node) if c.tag == "section"), len(node))
        node.insert(index, ET.Element(tag, {"name": edit.attribute, "val": edit.value}))

    def _remove(self, edit: ParamEdit) -> None:
        parts = _split(edit.section)
        if edit.attribute is None:
            parent = self._find("/".join(parts[:-1]), create=False)
            for child in [] if parent is None else parent.findall("section"):
                if child.get("name") == parts[-1]:
                    parent.remove(child)  # type: ignore[union-attr]
            return
        node = self._find(edit.section, create=False)
        for child in [] if node is None else list(node):
            if child.tag in ATTRIBUTE_TAGS.values() and child.get("name") == edit.attribute:
                node.remove(child)  # type: ignore[union-attr]

    def save(self) -> None:
        body = ET.tostring(self.root, encoding="unicode")
        self.path.write_text(self._prolog + body + "\n", encoding="utf-8",
                             errors="surrogateescape")


def _split(path: str) -> list[str]:
    parts = [p for p in path.strip("/").split("/") if p]
    if not parts:
        raise ParamsError(f"section path {path!r} names no section")
    return parts


def _strip_prolog_markup(text: str) -> str:
    """`text` with comments, the declaration and the DOCTYPE blanked (same length), so the
    first `<` left starts the root element."""
    def blank(m: re.Match[str]) -> str:
        return " " * len(m.group(0))
    text = re.sub(r"<!--.*?-->", blank, text, flags=re.S)
    text = re.sub(r"<\?.*?\?>", blank, text, flags=re.S)
    return re.sub(r"<!DOCTYPE[^>]*>", blank, text, flags=re.S)


def apply_edits(path: str | Path, edits: list[ParamEdit]) -> None:
    """Apply `edits` to the params file at `path`, in order, and save it once."""
    params = ParamsFile(path)
    for edit in edits:
        params.apply(edit)
    params.save()
