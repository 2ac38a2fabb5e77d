"""The one way a system keeps a plant context of the arm's measured positions: a cache
entry of the system's context (never a member mutated inside a Calc), recomputed only
when the arm's state input changes."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer


def DeclareArmPlantContext(system, plant, state_port, description: str):
    """Declare on ``system`` a cache entry holding a context of ``plant`` whose positions
    are the first 7 entries (q, rad) of ``state_port`` (the arm's q, v: 14). Returns the
    cache entry; ``entry.Eval(context)`` gives the plant context."""
    return system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(
            allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
            calc=lambda context, value: plant.SetPositions(value.get_mutable_value(),
                                                           state_port.Eval(context)[:7])),
        prerequisites_of_calc={state_port.ticket()})
