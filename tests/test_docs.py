"""The pages say what the code and the generated files say.

docs/interfaces.md is its generator's and lists every topic; every figure README.md and docs/ quote
from a run is marked with its source and equals it.
"""

from __future__ import annotations

import ast
import importlib
import json
import math
import re
import sys
import xml.etree.ElementTree as ET

from support.processes import REPO

sys.path.insert(0, str(REPO / "scripts" / "lib"))
import interfaces_reference  # noqa: E402

from netuav_common.topics import TOPICS  # noqa: E402
from netuav_netem.relay_config import RELAY_PARAMETERS  # noqa: E402
from netuav_sim.bag_evaluation import format_table  # noqa: E402

# Pages written by hand; docs/parameters.md, docs/bench.md and docs/reproduce/ are generated whole.
PAGES = [REPO / "README.md", REPO / "CONTRIBUTING.md",
         *(p for p in sorted((REPO / "docs").glob("*.md")) if p.name not in ("parameters.md", "bench.md"))]
# <!-- fig: SOURCE KEY FORMAT -->text<!-- /fig -->: SOURCE a JSON file under the repository (KEY dotted)
# or "python" (KEY "module:expression", evaluated in the module's namespace); text = format(value, FORMAT).
FIG = re.compile(r"<!-- fig: (\S+) (.+?) (\S+) -->(.*?)<!-- /fig -->")
NUM = r"-?\d+(?:,\d{3})*(?:\.\d+)?"
UNITS = r"(?:ms|us|s|mm|m/s²|m/s³|m/s|m|%|Hz|MiB|KiB|GiB|MB|B|msg/s|Mbps|dBm|min|x)"
FIGURE = re.compile(rf"(?<![\w.\-/]){NUM}(?:\s?(?:-|to)\s?{NUM})?\s?{UNITS}(?![\w/])")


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
    constants = {t.id: str(n.value.value) for n in tree.body if isinstance(n, ast.Assign)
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
            found.add(str(arg.value))
        elif isinstance(arg, ast.Name) and (arg.id in constants or arg.id in imported):
            found.add(constants.get(arg.id) or imported[arg.id])
        elif isinstance(arg, ast.JoinedStr):
            found.add("".join(str(v.value) if isinstance(v, ast.Constant) else "<i>" for v in arg.values))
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


def _source_value(source: str, key: str) -> object:
    if source == "python":
        module, expression = key.split(":", 1)
        return eval(expression, {"math": math, **vars(importlib.import_module(module))})  # noqa: S307
    value, parts = json.loads((REPO / source).read_text()), key.split(".")
    while parts:  # summary.json's own keys hold dots ("fig1.overshoot_m.0.5"): take the longest that is one
        if isinstance(value, list):
            value, parts = value[int(parts[0])], parts[1:]
            continue
        n = next((n for n in range(len(parts), 0, -1) if ".".join(parts[:n]) in value), None)
        assert n is not None, f"{source} has no key {key}"
        value, parts = value[".".join(parts[:n])], parts[n:]
    return value


def test_json_keys_resolve_through_dotted_names():
    """A marker's dotted key finds summary.json's entries, whose own names hold dots."""
    summary = json.loads((REPO / "docs" / "reproduce" / "summary.json").read_text())
    entry = next(k for k, v in summary.items() if isinstance(v, dict) and "mean" in v and "." in k)
    assert _source_value("docs/reproduce/summary.json", f"{entry}.mean") == summary[entry]["mean"]


def test_quoted_figures_equal_their_sources():
    """Each marked figure, formatted as its marker says, is the text the page shows."""
    marks = [(page.name, m) for page in PAGES for m in FIG.finditer(page.read_text())]
    assert len({name for name, _ in marks}) >= 3, "the markers were not found"
    wrong = [f"{name}: {m.group(2)} = {format(_source_value(m.group(1), m.group(2)), m.group(3))}, page says "
             f"{m.group(4)}" for name, m in marks if format(_source_value(m.group(1), m.group(2)), m.group(3))
             != m.group(4)]
    assert not wrong, "\n".join(wrong)


def test_readme_demo_table_is_the_committed_run():
    """The README's demo table is what evaluate_bag prints for docs/demo/summary.json; its plot is beside it."""
    block = re.search(r"<!-- demo: (\S+) -->\n```\n(.*?)\n```\n<!-- end of demo -->",
                      (REPO / "README.md").read_text(), re.S)
    assert block is not None, "README.md lacks the demo block"
    summary = json.loads((REPO / block.group(1)).read_text())
    assert block.group(2) == format_table(summary), f"copy a demo run's summary.json to {block.group(1)} " \
        "and its table into README.md"
    assert (REPO / "docs" / "demo" / "trajectories.png").stat().st_size > 0


def _prose(text: str) -> str:
    """``text`` without code, generated sections and marked figures: what a person wrote as prose."""
    for pattern in (r"```.*?```", r"<!-- BEGIN generated:(\w+) -->.*?<!-- END generated:\1 -->",
                    r"<!-- claims: .*?<!-- end of claims -->", FIG.pattern, r"`[^`]*`"):
        text = re.sub(pattern, "", text, flags=re.S)
    return text


def _significant(number: str) -> int:
    digits = number.lstrip("-").replace(",", "")
    kept = digits.replace(".", "").lstrip("0")
    return len(kept if "." in digits else kept.rstrip("0"))


def unmarked_figures(text: str) -> list[str]:
    """Numbers with a unit in ``text``'s prose that look measured: three or more significant digits.

    Settings, bounds, defaults and the paper's own numbers are round (1 s, 0.2 s, 10 Hz, 95 %, 5,000
    msg/s) and pass; so do byte sizes that are powers of two (a chosen buffer, 256 KiB). A figure a run
    produced has more digits and must be marked with its source (or generated into the page).
    """
    out = []
    for m in FIGURE.finditer(_prose(text)):
        numbers = re.findall(NUM, m.group(0))
        if max(_significant(n) for n in numbers) < 3:
            continue
        if m.group(0).endswith("B") and all(math.log2(float(n.replace(",", ""))).is_integer() for n in numbers):
            continue
        out.append(m.group(0))
    return out


def test_the_scan_tells_results_from_settings():
    """A quoted result is caught; a setting, code, a marked figure and a generated section are not."""
    assert unmarked_figures("observation age at use: mean 2.208 s, 1,829 msg/s") == ["2.208 s", "1,829 msg/s"]
    assert unmarked_figures("default 1 s, every 0.2 s, at 10 Hz, 95 % intervals, 20,000 msg/s, 256 KiB") == []
    assert unmarked_figures("`0.339 m` and <!-- fig: x.json a.b .3f -->0.339<!-- /fig --> m") == []
    assert unmarked_figures("<!-- BEGIN generated:t -->\n0.339 m\n<!-- END generated:t -->") == []


def test_no_unmarked_figures_in_prose():
    """README.md and docs/ quote no figure from a run unless it is marked with its source."""
    found = {page.name: unmarked_figures(page.read_text()) for page in PAGES}
    assert not {k: v for k, v in found.items() if v}, f"mark these with <!-- fig: ... --> or drop them: {found}"


def test_every_package_has_a_changelog_at_its_version():
    """Each CHANGELOG.rst is catkin's format, titled by its name, its newest version package.xml's (one for all)."""
    manifests = [*sorted(REPO.glob("netuav_*/package.xml")), REPO / "tests" / "package.xml"]
    assert len(manifests) == 10
    versions = {ET.parse(m).getroot().findtext("version") for m in manifests}
    assert len(versions) == 1, f"the packages are released together, at one version: {versions}"
    for manifest in manifests:
        root = ET.parse(manifest).getroot()
        name, version = root.findtext("name"), root.findtext("version")
        lines = (manifest.parent / "CHANGELOG.rst").read_text().splitlines()
        title = f"Changelog for package {name}"
        assert lines[:3] == ["^" * len(title), title, "^" * len(title)], f"{name}: catkin's header"
        assert lines[4:6] == ["Forthcoming", "-----------"], f"{name}: a Forthcoming section first"
        releases = [line for line in lines if re.fullmatch(r"\d+\.\d+\.\d+ \(\d{4}-\d{2}-\d{2}\)", line)]
        # a package added since the last release has only Forthcoming: the next release names it for all
        assert not releases or releases[0].split()[0] == version, \
            f"{name}: newest entry {releases[:1]}, package.xml {version}"
