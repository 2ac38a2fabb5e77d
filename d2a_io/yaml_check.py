"""YAML text checked for structure before a typed loader sees it.

``pydrake.common.yaml.yaml_load_typed`` (like most YAML loaders) takes the last of two
equal keys without a word, and recurses once per nesting level (a document nested
100 000 deep ends in RecursionError). :func:`check_yaml_text` walks PyYAML's event stream
(an iterative parser: no recursion) and refuses a duplicate key, naming it and its line,
and a nesting deeper than ``max_depth``.
"""

from __future__ import annotations


def check_yaml_text(text: str, where: str = "YAML", *, max_depth: int = 64) -> None:
    """ValueError naming ``where``, the line and the key, for a duplicate mapping key or a
    nesting deeper than ``max_depth``; YAML syntax errors are left to the loader."""
    import yaml
    from yaml.events import (AliasEvent, MappingEndEvent, MappingStartEvent, ScalarEvent,
                             SequenceEndEvent, SequenceStartEvent)

    stack = []   # frames: [is_mapping, expecting_key, keys seen]

    def node_done():
        if stack and stack[-1][0]:
            stack[-1][1] = not stack[-1][1]

    try:
        for ev in yaml.parse(text):
            if isinstance(ev, (MappingStartEvent, SequenceStartEvent)):
                if len(stack) >= max_depth:
                    raise ValueError(f"{where}, line {ev.start_mark.line + 1}: nested deeper than "
                                     f"{max_depth} levels (a scenario nests 5)")
                if stack and stack[-1][0] and stack[-1][1]:
                    stack[-1][2].add(object())           # a complex key: never equal
                stack.append([isinstance(ev, MappingStartEvent), True, set()])
            elif isinstance(ev, (MappingEndEvent, SequenceEndEvent)):
                stack.pop()
                node_done()
            elif isinstance(ev, (ScalarEvent, AliasEvent)):
                if stack and stack[-1][0] and stack[-1][1] and isinstance(ev, ScalarEvent):
                    key = ev.value
                    if key in stack[-1][2] and key != "<<":
                        shown = key if len(key) <= 40 else key[:40] + "..."
                        raise ValueError(f"{where}, line {ev.start_mark.line + 1}: duplicate key "
                                         f"{shown!r} (the second would silently replace the first)")
                    stack[-1][2].add(key)
                node_done()
    except yaml.YAMLError:
        return          # the loader reports syntax errors with its own message


def checked_yaml_text(path=None, data: str | None = None, where: str | None = None) -> str:
    """The text of a YAML file (a regular file within the size limit of the ``"yaml"`` kind)
    or string, checked by :func:`check_yaml_text` against the limits of ``models.limits``."""
    from models import limits

    from .inputs import read_input_text

    where = where or (str(path) if path is not None else "YAML")
    if path is not None:
        data = read_input_text(path, "yaml")
    if data is None:
        raise ValueError(f"{where}: no YAML given")
    if len(data) > limits.MAX_YAML_BYTES:
        raise ValueError(f"{where}: {len(data)} characters, more than the {limits.MAX_YAML_BYTES} "
                         "a YAML document may have")
    check_yaml_text(data, where, max_depth=limits.MAX_YAML_DEPTH)
    return data
