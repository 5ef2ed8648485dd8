"""Every package.xml names only dependencies rosdep can resolve, and every package carries the license file."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import yaml
from support.processes import REPO

DEPENDS = ("depend", "build_depend", "buildtool_depend", "exec_depend", "test_depend", "build_export_depend")


def _manifests() -> dict[str, ET.Element]:
    """Package name -> manifest, the cross-package tests' own (tests/) included."""
    paths = [*sorted(REPO.glob("netuav_*/package.xml")), REPO / "tests" / "package.xml"]
    return {ET.parse(p).getroot().findtext("name"): ET.parse(p).getroot() for p in paths}


def _directory(name: str) -> str:
    return "tests" if name == "netuav_system_tests" else name


def test_dependencies_are_rosdep_keys():
    """Keys checked against ros/rosdistro (tests/rosdistro_keys.yaml names the commit); none is a placeholder."""
    checked = yaml.safe_load((REPO / "tests" / "rosdistro_keys.yaml").read_text())
    known = set(checked["rosdep"]) | set(checked["jazzy"])
    manifests = _manifests()
    assert len(manifests) == 10
    unknown = {name: sorted(dep.text for tag in DEPENDS for dep in root.iter(tag)
                            if dep.text not in known and dep.text not in manifests)
               for name, root in manifests.items()}
    assert not any(unknown.values()), unknown


def test_license_and_maintainer_are_real():
    """Apache-2.0 in every manifest, the LICENSE text beside it, and a maintainer address that is not a placeholder."""
    assert "Apache License" in (REPO / "LICENSE").read_text() and "Version 2.0" in (REPO / "LICENSE").read_text()
    for name, root in _manifests().items():
        assert root.findtext("license") == "Apache-2.0", name
        assert (REPO / _directory(name) / "LICENSE").read_text() == (REPO / "LICENSE").read_text(), name
        email = root.find("maintainer").get("email")
        assert email.endswith("@users.noreply.github.com"), (name, email)


def test_the_parameter_reference_is_the_declared_one():
    """docs/parameters.md is what scripts/lib/param_reference.py prints from the nodes' specs."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(REPO / "scripts" / "lib" / "param_reference.py")], capture_output=True,
                         text=True, check=True).stdout
    assert out == (REPO / "docs" / "parameters.md").read_text(), "regenerate docs/parameters.md"


def test_parameter_files_are_the_defaults(ros_domain):
    """<pkg>/config/<node>.yaml are generated from the specs; rcl parses each into exactly those values."""
    import sys

    import rclpy
    from rclpy.context import Context

    sys.path.insert(0, str(REPO / "scripts" / "lib"))
    import param_reference

    from netuav_common.ros.parameters import declare_specs, make_node
    from netuav_common.ros_params import flat_parameters

    files = param_reference.yaml_files()
    assert len(files) == 6
    for (path, text), (title, specs) in zip(files.items(), param_reference.NODES):
        assert path.read_text() == text, f"regenerate {path} (scripts/lib/param_reference.py --yaml)"
        context = Context()
        rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context, domain_id=ros_domain)
        try:
            node = make_node(title.split(" ")[0], namespace="/fleet_x", context=context,
                             start_parameter_services=False)
            given = flat_parameters(node)
            defaults = {s.name: s.default for s in specs}
            assert given == {k: v for k, v in defaults.items() if v != []}, path  # [] is commented out
            assert declare_specs(node, specs) == defaults, path
            node.destroy_node()
        finally:
            rclpy.shutdown(context=context)
