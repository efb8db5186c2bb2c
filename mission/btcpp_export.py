"""A mission file for Groot2 and BehaviorTree.CPP's tools: ``mission tree --format btcpp``.

The file's trees (its ``<Include>``s inlined: one file that stands alone) and a
``<TreeNodesModel>`` generated from the node library: every node type the trees use, under its
BT.CPP category (Action, Condition, Control, Decorator), with its ports (direction, type, default,
description as the port's text) and its one-line description (BT.CPP 4's ``<MetadataFields>``),
so that Groot2's editor shows the palette. ``nodes_table`` is ``mission nodes``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from story import treefile

#: Python types as BT.CPP names them in a model
CPP_TYPES = {int: "int", float: "double", str: "std::string", bool: "bool"}


def kind_of(cls) -> str:
    return getattr(cls, "KIND", "Action")


def type_name(t) -> str:
    return CPP_TYPES.get(t, getattr(t, "__name__", str(t)))


def ports_of(cls) -> list[dict]:
    """Each port of a node type: name, direction (input/output), type, default, description."""
    out = []
    bound = getattr(cls, "PORT_OF", {})
    key_of = {p: k for k, p in bound.items()}
    for direction, ports in (("input", cls.input_ports()), ("output", cls.output_ports())):
        for name, info in ports.items():
            default = None
            if info.has_default:
                default = str(info.default_value)
            elif name in key_of:
                default = "{" + key_of[name] + "}"
            out.append({"name": name, "direction": direction, "type": type_name(info.data_type),
                        "default": default, "description": info.description})
    return out


def _inline(path: str, root: ET.Element, seen: set[str]) -> list[ET.Element]:
    trees = []
    for child in root:
        if child.tag in ("Include", "Import"):
            src = child.attrib.get("path") or child.attrib.get("src") or child.attrib.get("file")
            full = os.path.abspath(os.path.join(os.path.dirname(path), src))
            if full not in seen:
                seen.add(full)
                trees += _inline(full, ET.parse(full).getroot(), seen)
        elif child.tag == "BehaviorTree":
            trees.append(child)
    return trees


def used_types(trees: list[ET.Element], registry: dict) -> list[str]:
    tags = []
    for t in trees:
        for el in t.iter():
            if el.tag in registry and el.tag not in tags:
                tags.append(el.tag)
    return tags


def model_element(tags: list[str], registry: dict) -> ET.Element:
    model = ET.Element("TreeNodesModel")
    for tag in tags:
        cls = registry[tag]
        node = ET.SubElement(model, kind_of(cls), {"ID": tag})
        for p in ports_of(cls):
            attrs = {"name": p["name"], "type": p["type"]}
            if p["default"] is not None:
                attrs["default"] = p["default"]
            ET.SubElement(node, f"{p['direction']}_port", attrs).text = p["description"] or None
        if getattr(cls, "DESCRIPTION", ""):
            meta = ET.SubElement(node, "MetadataFields")
            ET.SubElement(meta, "Metadata", {"description": cls.DESCRIPTION})
    return model


def export_btcpp(path: str | os.PathLike, registry: dict) -> str:
    """The mission file, checked (``story.treefile.check``), as one BT.CPP v4 document with its
    ``<TreeNodesModel>``. Raises ``story.treefile.TreeFileError``."""
    path = str(path)
    main = treefile.check(path, registry)
    src = ET.parse(path).getroot()
    trees = _inline(os.path.abspath(path), src, {os.path.abspath(path)})
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": main})
    for t in trees:
        root.append(t)
    root.append(model_element(used_types(trees, registry), registry))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def nodes_table(registry: dict) -> str:
    """``mission nodes``: each node type by category, its description and its ports."""
    lines = []
    for kind in ("Control", "Decorator", "Condition", "Action"):
        tags = sorted(t for t, c in registry.items() if kind_of(c) == kind)
        if not tags:
            continue
        lines.append(f"{kind} ({len(tags)})")
        for tag in tags:
            cls = registry[tag]
            lines.append(f"  {tag:<24} {getattr(cls, 'DESCRIPTION', '')}")
            for p in ports_of(cls):
                arrow = "in " if p["direction"] == "input" else "out"
                default = f" = {p['default']}" if p["default"] is not None else ""
                lines.append(f"      {arrow} {p['name']}: {p['type']}{default}  {p['description']}".rstrip())
        lines.append("")
    return "\n".join(lines)


def nodes_json(registry: dict) -> list[dict]:
    return [{"id": tag, "kind": kind_of(cls), "description": getattr(cls, "DESCRIPTION", ""), "ports": ports_of(cls)}
            for tag, cls in sorted(registry.items())]
