"""Where a simulation tick's time goes: instruments the Python systems of the
compliant stack and times the contact query on its own.

Used by ``apps.bench_sim --profile``. The Python callbacks are timed by
wrapping their methods on the class while the diagram is built and run (the
wrappers are removed afterwards); the contact query is timed by repeating
SceneGraph's query at states sampled during the run; the rest of the tick
(the multibody dynamics and the SAP contact solve, in C++) is what remains of
the measured wall time."""

from __future__ import annotations

import contextlib
import functools
import time
from collections import defaultdict

QUERY_REPEATS = 20


@contextlib.contextmanager
def timed_methods(targets: dict):
    """Wrap ``{label: (cls, method name)}`` so each call adds its exclusive
    wall time (s: less the time of wrapped calls nested in it) to the yielded
    ``{label: seconds}``; restore the classes on exit."""
    totals = defaultdict(float)
    nested = [0.0]            # time of finished inner calls, per open call
    saved = []
    for label, (cls, name) in targets.items():
        original = getattr(cls, name)

        def wrapper(*args, _f=original, _label=label, **kwargs):
            nested.append(0.0)
            t0 = time.perf_counter()
            try:
                return _f(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                inner = nested.pop()
                totals[_label] += elapsed - inner
                nested[-1] += elapsed
        saved.append((cls, name, original))
        setattr(cls, name, functools.wraps(original)(wrapper))
    try:
        yield totals
    finally:
        for cls, name, original in saved:
            setattr(cls, name, original)


def python_targets() -> dict:
    """The compliant stack's per-tick Python callbacks."""
    from systems.control.cartesian_impedance_controller import CartesianImpedanceController
    from systems.control.trajectory_substepper import TrajectorySubstepper
    return {
        "controller_kinematics": (CartesianImpedanceController, "_CalcScratch"),
        "controller_law": (CartesianImpedanceController, "_UpdateTorque"),
        "substepper_update": (TrajectorySubstepper, "_Update"),
        "substepper_setpoint": (TrajectorySubstepper, "_CalcSetpoint"),
    }


def contact_query_seconds(scene_graph, root_context, repeats: int = QUERY_REPEATS) -> float:
    """Mean wall time (s) of one contact query at the current state, as the
    plant makes it (hydroelastic with point-contact fallback, polygons)."""
    from pydrake.geometry import HydroelasticContactRepresentation
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root_context))
    t0 = time.perf_counter()
    for _ in range(repeats):
        query.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kPolygon)
    return (time.perf_counter() - t0) / repeats
