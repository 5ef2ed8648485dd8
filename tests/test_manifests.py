"""Every package.xml names only dependencies rosdep can resolve, and every package carries the license file."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import yaml
from support.processes import REPO

DEPENDS = ("depend", "build_depend", "buildtool_depend", "exec_depend", "test_depend", "build_export_depend")


def _manifests() -> dict[str, ET.Element]:
    return {p.parent.name: ET.parse(p).getroot() for p in sorted(REPO.glob("netuav_*/package.xml"))}


def test_every_dependency_is_a_workspace_package_or_a_rosdistro_key():
    """Keys checked against ros/rosdistro (tests/rosdistro_keys.yaml names the commit); none is a placeholder."""
    checked = yaml.safe_load((REPO / "tests" / "rosdistro_keys.yaml").read_text())
    known = set(checked["rosdep"]) | set(checked["jazzy"])
    manifests = _manifests()
    assert len(manifests) == 7
    unknown = {name: sorted(dep.text for tag in DEPENDS for dep in root.iter(tag)
                            if dep.text not in known and dep.text not in manifests)
               for name, root in manifests.items()}
    assert not any(unknown.values()), unknown


def test_license_and_maintainer_are_real():
    """Apache-2.0 in every manifest, the LICENSE text beside it, and a maintainer address that is not a placeholder."""
    assert "Apache License" in (REPO / "LICENSE").read_text() and "Version 2.0" in (REPO / "LICENSE").read_text()
    for name, root in _manifests().items():
        assert root.findtext("license") == "Apache-2.0", name
        assert (REPO / name / "LICENSE").read_text() == (REPO / "LICENSE").read_text(), name
        email = root.find("maintainer").get("email")
        assert email.endswith("@users.noreply.github.com"), (name, email)


def test_the_parameter_reference_is_the_declared_one():
    """docs/parameters.md is what scripts/lib/param_reference.py prints from the nodes' specs."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(REPO / "scripts" / "lib" / "param_reference.py")], capture_output=True,
                         text=True, check=True).stdout
    assert out == (REPO / "docs" / "parameters.md").read_text(), "regenerate docs/parameters.md"
