"""Lexical values and element helpers of SSP XML: ``xs:double``, integers, booleans, namespaced tags."""

import math
import re

from .validate import NS

DOUBLE_PATTERN = re.compile(r"^\s*(?:[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?INF|NaN)\s*$")
INTEGER_PATTERN = re.compile(r"^\s*[+-]?\d+\s*$")
BOOLEAN_WORDS = {"true": True, "1": True, "false": False, "0": False}


def q(prefix, name):
    """The Clark name ``{namespace}name`` of ``prefix:name``."""
    return f"{{{NS[prefix]}}}{name}"


def prefixed_tag(tag):
    """``prefix:name`` of a Clark tag ``{namespace}name`` in the SSP namespaces (else the tag as is)."""
    if not isinstance(tag, str):
        return str(tag)
    for prefix, uri in NS.items():
        if tag.startswith(f"{{{uri}}}"):
            return f"{prefix}:{tag[len(uri) + 2:]}"
    return tag


def element_children(element, tag=None):
    """Element children (no comments or processing instructions), optionally only ``tag``."""
    return [child for child in element if isinstance(child.tag, str) and (tag is None or child.tag == tag)]


def parse_double(text):
    """An ``xs:double`` lexical value as ``float``, or ``None``."""
    if text is None or not DOUBLE_PATTERN.match(text):
        return None
    text = text.strip()
    return float(text.replace("INF", "inf"))


def parse_finite(text):
    """An ``xs:double`` that is finite, or ``None``."""
    value = parse_double(text)
    return value if value is not None and math.isfinite(value) else None
