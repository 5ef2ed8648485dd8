"""The generated sections of docs/interfaces.md: topics, parameters and messages.

    python3 scripts/lib/interfaces_reference.py --write     # rewrite the sections in docs/interfaces.md
    python3 scripts/lib/interfaces_reference.py             # print the page as it should be

Each section sits between ``<!-- BEGIN generated:<name> -->`` and ``<!-- END generated:<name> -->``;
the prose around them is written by hand. Topics come from ``netuav_common.topics.TOPICS``, parameters
from the specs the nodes declare (the tables of :mod:`param_reference`), messages from
``netuav_msgs/msg/*.msg`` and the comments above each field.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass

from param_reference import NODES, REPO

from netuav_common.param_specs import reference_table
from netuav_common.topics import TOPICS

PAGE = REPO / "docs" / "interfaces.md"
MSG_DIR = REPO / "netuav_msgs" / "msg"
_BLOCK = re.compile(r"(<!-- BEGIN generated:(\w+) -->\n).*?(<!-- END generated:\2 -->)", re.S)


@dataclass(frozen=True)
class MsgField:
    """One field or constant of a ``.msg`` file with the comment above it."""

    type: str
    name: str
    comment: str


def parse_msg(text: str) -> tuple[str, list[MsgField]]:
    """(the file's leading comment, its fields and constants in order).

    A comment paragraph directly above a field documents it; the first paragraph, when a blank line
    separates it from the first field, describes the message.
    """
    paragraphs: list[list[str]] = [[]]
    for line in text.splitlines():
        paragraphs[-1].append(line) if line.strip() else paragraphs.append([])
    head, fields = "", []
    for i, para in enumerate(p for p in paragraphs if p):
        comment = " ".join(line.lstrip("#").strip() for line in para if line.startswith("#"))
        decls = [line.split("#")[0].strip() for line in para if not line.startswith("#")]
        if i == 0 and not decls:
            head = comment
            continue
        for decl in decls:
            kind, name = decl.split(None, 1)
            name = name.replace(" ", "")
            fields.append(MsgField(kind, name, comment or ("constant" if "=" in name else "")))
    return head, fields


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def topics_section() -> str:
    """The table of ``TOPICS``."""
    rows = ["| topic | type | frame | publisher | subscribers | QoS | rate | what |", "|---" * 8 + "|"]
    rows += [f"| `{t.name}` | {t.type} | {t.frame} | {t.publisher} | {t.subscribers} | {t.qos} | {t.rate} "
             f"| {_cell(t.what)} |" for t in TOPICS]
    return "\n".join(rows)


def parameters_section() -> str:
    """One table per node, as in docs/parameters.md."""
    return "\n\n".join(f"### {title}\n\n{reference_table(specs)}" for title, specs in NODES)


def messages_section() -> str:
    """One table per ``.msg`` file: each field, its type and the comment above it."""
    out = []
    for path in sorted(MSG_DIR.glob("*.msg")):
        head, fields = parse_msg(path.read_text())
        rows = ["| field | type | meaning (unit, frame, clock) |", "|---|---|---|"]
        rows += [f"| `{f.name}` | `{f.type}` | {_cell(f.comment)} |" for f in fields]
        out.append(f"### [{path.stem}](../netuav_msgs/msg/{path.name})\n\n{head}\n\n" + "\n".join(rows))
    return "\n\n".join(out)


SECTIONS = {"topics": topics_section, "parameters": parameters_section, "messages": messages_section}


def render(page: str) -> str:
    """``page`` with every generated section rewritten; raises KeyError for an unknown section name."""
    return _BLOCK.sub(lambda m: f"{m.group(1)}{SECTIONS[m.group(2)]()}\n{m.group(3)}", page)


def main() -> None:
    text = render(PAGE.read_text())
    if sys.argv[1:] == ["--write"]:
        PAGE.write_text(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
