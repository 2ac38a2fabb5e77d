"""Test helpers: a Diagram's wiring as text, to compare with connections listed by hand,
and a task config's refusals."""

import dataclasses
import re

import pytest
from pydrake.systems.framework import InputPortIndex, OutputPortIndex


def edges(diagram) -> set:
    """Every internal connection, as 'system.input <- system.output'."""
    return {f"{i.get_name()}.{i.get_input_port(j).get_name()} <- "
            f"{o.get_name()}.{o.get_output_port(k).get_name()}"
            for (i, j), (o, k) in diagram.connection_map().items()}


def exported_inputs(diagram) -> dict:
    """Each exported input's name: the sorted 'system.input's it feeds."""
    return {diagram.get_input_port(n).get_name():
            sorted(f"{s.get_name()}.{s.get_input_port(j).get_name()}"
                   for s, j in diagram.GetInputPortLocators(InputPortIndex(n)))
            for n in range(diagram.num_input_ports())}


def exported_outputs(diagram) -> dict:
    """Each exported output's name: the 'system.output' it exports."""
    out = {}
    for n in range(diagram.num_output_ports()):
        s, j = diagram.get_output_port_locator(OutputPortIndex(n))
        out[diagram.get_output_port(n).get_name()] = f"{s.get_name()}.{s.get_output_port(j).get_name()}"
    return out


def assert_refused(config, changes: dict, message: str | None, *, first: str = "horizon") -> None:
    """``config`` with ``changes`` is refused by its ``validate()`` with exactly
    ``message``; with ``message`` None, by an earlier check whose message holds
    ``first`` (a non-integer horizon is refused by the scenario check first)."""
    changed = dataclasses.replace(config, **changes)
    pattern = first if message is None else "^" + re.escape(message) + "$"
    with pytest.raises(ValueError, match=pattern):
        changed.validate()
