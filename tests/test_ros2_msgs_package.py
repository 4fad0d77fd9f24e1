"""ros2/zencbf_msgs is a ROS 2 interface package of exactly the definitions zencbf hashes."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from schemas.definitions import MSG_DIR, message_def

PKG = Path(__file__).resolve().parent.parent / "ros2" / "zencbf_msgs"


def test_its_msg_files_are_the_schemas_own():
    assert (PKG / "msg").resolve() == (MSG_DIR / "zencbf_msgs").resolve()


def test_cmakelists_generates_every_message_of_the_package():
    text = (PKG / "CMakeLists.txt").read_text()
    listed = sorted(re.findall(r'"msg/(\w+)\.msg"', text))
    assert listed == sorted(p.stem for p in (PKG / "msg").glob("*.msg"))
    assert "project(zencbf_msgs)" in text and "rosidl_generate_interfaces" in text


def test_package_xml_declares_what_the_messages_use():
    root = ET.parse(PKG / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "zencbf_msgs"
    depends = {e.text for e in root.findall("depend")}
    used = {
        dep.split("/")[0]
        for p in (PKG / "msg").glob("*.msg")
        for dep in message_def(f"zencbf_msgs/msg/{p.stem}").dependencies()
    }
    assert used - {"zencbf_msgs"} <= depends
    assert root.findtext("member_of_group") == "rosidl_interface_packages"
    assert {e.text for e in root.findall("buildtool_depend")} >= {
        "ament_cmake",
        "rosidl_default_generators",
    }
