"""The reference pages say what the code declares: docs/interfaces.md is the generator's, and it lists every topic."""

from __future__ import annotations

import ast
import sys

from support.processes import REPO

sys.path.insert(0, str(REPO / "scripts" / "lib"))
import interfaces_reference  # noqa: E402

from netuav_common.topics import TOPICS  # noqa: E402
from netuav_netem.relay_config import RELAY_PARAMETERS  # noqa: E402


def test_interfaces_page_is_generated():
    """Every generated section is present and equal to what the generator writes from the specs and .msg files."""
    page = interfaces_reference.PAGE.read_text()
    for name in interfaces_reference.SECTIONS:
        assert page.count(f"<!-- BEGIN generated:{name} -->") == 1, f"docs/interfaces.md lacks section {name}"
    assert interfaces_reference.render(page) == page, \
        "docs/interfaces.md is stale: python3 scripts/lib/interfaces_reference.py --write"


def test_msg_comments_reach_the_page():
    """Each field of each .msg file is a row of its table, with the comment written above it in the file."""
    page = interfaces_reference.PAGE.read_text()
    for path in sorted((REPO / "netuav_msgs" / "msg").glob("*.msg")):
        lines = path.read_text().splitlines()
        section = page.split(f"### [{path.stem}]")[1].split("\n### ")[0]
        for k, line in enumerate(lines):
            if not line.strip() or line.startswith("#"):
                continue
            kind, name = line.split()[:2]
            above = lines[k - 1].lstrip("# ").strip() if k and lines[k - 1].startswith("#") else ""
            row = next((r for r in section.splitlines() if r.startswith(f"| `{name}` | `{kind}` |")), None)
            assert row is not None, f"{path.name}: {name} has no row"
            assert above.replace("|", "\\|") in row, f"{path.name}: {name}'s row lacks {above!r}"


def _topic_literals(tree: ast.Module) -> set[str]:
    """The topic argument of every create_publisher/create_subscription call whose name the source spells out."""
    constants = {t.id: n.value.value for n in tree.body if isinstance(n, ast.Assign)
                 for t in n.targets if isinstance(t, ast.Name) and isinstance(n.value, ast.Constant)}
    imported = {"DIAGNOSTICS_TOPIC": "/diagnostics", "TF_TOPIC": "/tf"}  # netuav_common.topics, spelled out here
    found = set()
    for call in ast.walk(tree):
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                and call.func.attr in ("create_publisher", "create_subscription") and len(call.args) >= 2):
            continue
        arg = call.args[1]
        if isinstance(arg, ast.Call) and isinstance(arg.func, ast.Attribute) and arg.func.attr == "format":
            arg = arg.func.value  # GROUND_TRUTH_TOPIC.format(i=uav)
        if isinstance(arg, ast.Constant):
            found.add(arg.value)
        elif isinstance(arg, ast.Name) and (arg.id in constants or arg.id in imported):
            found.add(constants.get(arg.id) or imported[arg.id])
        elif isinstance(arg, ast.JoinedStr):
            found.add("".join(v.value if isinstance(v, ast.Constant) else "<i>" for v in arg.values))
    return found


def test_every_node_topic_is_listed():
    """Each topic a node module names (and each default relay route) is a row of netuav_common.topics.TOPICS."""
    listed = {t.name for t in TOPICS}
    named: dict[str, str] = {}
    for path in sorted(REPO.glob("netuav_*/netuav_*/*.py")):
        # a vehicle node runs in the namespace uav<i>: its relative names are under it
        inner = "uav<i>/" if path.name == "vehicle_node.py" else ""
        for topic in _topic_literals(ast.parse(path.read_text())):
            topic = topic.replace("{i}", "<i>")  # a .format pattern
            named[topic if topic.startswith("/") else inner + topic] = path.name
    for spec in RELAY_PARAMETERS:
        if spec.name.startswith("routes."):
            named[spec.default.replace("{i}", "<i>")] = "relay_config.py"  # the pattern's UAV id
    # the nodes above cover every fixed name; a miss here would mean the scan found nothing
    assert {"uav<i>/state", "ground/uav<i>/control", "/diagnostics", "/tf", "/clock"} <= set(named)
    missing = {t: f for t, f in named.items() if t not in listed}
    assert not missing, f"topics named by the nodes but not in netuav_common.topics.TOPICS: {missing}"
