"""ROS 2 message definitions as rosbag2 embeds them in MCAP schemas (encoding ``ros2msg``).

rosbag2's ``LocalMessageDefinitionSource`` reads ``share/<pkg>/msg/<Name>.msg`` from the ament
prefixes and concatenates, depth first, the text of the type and of every dependency it has not
yet emitted, each dependency preceded by a line of 80 ``=`` and a line ``MSG: pkg/Name``. The
dependencies of one text are the non-primitive field types, sorted (rosbag2 keeps them in a
``std::set``), a type without a package taking the package of the text that names it. This
module reproduces that, so an MCAP written here decodes in Foxglove, rosbags, ``ros2 bag`` and
``mcap-ros2-support`` without this workspace.

The type description hash (RIHS01) comes from the ``.json`` type description rosidl installs
next to every ``.msg``. No rclpy import: this works on any machine with the share directories.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

DELIMITER = "=" * 80

PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# The regex rosbag2 uses on a .msg text to find field types (message_definition_source.cpp).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_BOUNDED_STRING = re.compile(r"^w?string<=\d+$")


class DefinitionNotFound(LookupError):
    """No .msg file for a type on any of the search prefixes."""


def split_type(msgtype: str) -> tuple[str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> ('pkg', 'Name')."""
    parts = msgtype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a ROS 2 message type name: {msgtype!r}")


def normalise_type(msgtype: str) -> str:
    """'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name' (the form rosbag2 stores)."""
    pkg, name = split_type(msgtype)
    return f"{pkg}/msg/{name}"


def search_prefixes() -> list[Path]:
    """Where share/<pkg>/msg/*.msg is looked up: AMENT_PREFIX_PATH, then this venv, then the
    workspace install (so the module works even before env.sh is sourced)."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    top = Path(__file__).resolve().parents[2]
    install = top / "ros2_ws" / "install"
    if install.is_dir():
        prefixes.extend(sorted(p for p in install.iterdir() if p.is_dir()))
    seen: list[Path] = []
    for p in prefixes:
        if p not in seen:
            seen.append(p)
    return seen


@cache
def _find(pkg: str, name: str, suffix: str) -> Path:
    for prefix in search_prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise DefinitionNotFound(f"{pkg}/msg/{name}{suffix} not found under {search_prefixes()}")


def msg_text(msgtype: str) -> str:
    """The verbatim .msg text of one type."""
    pkg, name = split_type(msgtype)
    return _find(pkg, name, ".msg").read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text as 'pkg/Name', sorted like rosbag2's set."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        ftype = match.group(1)
        if ftype in PRIMITIVE_TYPES or _BOUNDED_STRING.match(ftype):
            continue
        if "/" not in ftype:
            ftype = f"{package}/{ftype}"
        pkg, name = split_type(ftype)
        deps.add(f"{pkg}/{name}")
    return sorted(deps)


@cache
def full_definition(msgtype: str) -> str:
    """The concatenated definition rosbag2 writes as the schema data of ``msgtype``."""
    seen: set[str] = set()

    def append(t: str) -> str:
        pkg, _ = split_type(t)
        text = msg_text(t)
        out = text
        for dep in dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            out += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep)
        return out

    pkg, name = split_type(msgtype)
    seen.add(f"{pkg}/{name}")
    return append(msgtype)


@cache
def type_hash(msgtype: str) -> str:
    """RIHS01 type description hash from the installed .json, '' if it cannot be found."""
    pkg, name = split_type(msgtype)
    try:
        data = json.loads(_find(pkg, name, ".json").read_text())
    except (DefinitionNotFound, ValueError):
        return ""
    want = f"{pkg}/msg/{name}"
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == want:
            return str(entry.get("hash_string", ""))
    return ""


def definition_starts_with_header_and_seq(text: str) -> bool:
    """True for a (full or plain) definition whose first fields are ``std_msgs/Header header``
    then ``uint64 seq`` (the project's VehicleState and ActuatorCommand): the recorder reads
    seq from their raw CDR bytes and checks its contiguity."""
    main = text.split("\n" + DELIMITER + "\n", 1)[0]
    fields = []
    for line in main.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            fields.append(line.split()[:2])
        if len(fields) == 2:
            break
    return fields in ([["std_msgs/Header", "header"], ["uint64", "seq"]],
                      [["std_msgs/msg/Header", "header"], ["uint64", "seq"]])


def starts_with_header_and_seq(msgtype: str) -> bool:
    """:func:`definition_starts_with_header_and_seq` for an installed type."""
    try:
        return definition_starts_with_header_and_seq(msg_text(msgtype))
    except (DefinitionNotFound, ValueError):
        return False
