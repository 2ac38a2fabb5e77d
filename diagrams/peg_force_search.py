"""The force-guided search in the peg-in-hole diagram: its typed config (the
scenario file's ``force_search:``) and the builder step that adds it where the
residual acts (systems.peg_in_hole.force_guided_search)."""

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import Adder, Gain, MatrixGain, Multiplexer, Saturation

from systems.peg_in_hole.force_guided_search import ForceGuidedSearch, SearchGeometry


@dataclass
class ForceSearchConfig:
    """Parameters of ForceGuidedSearch (m, N; see its docstring). Defaults:
    tuned on validation seeds in the tight condition (docs/hard_residual.md)."""
    touch_depth: float = 0.0015
    lift: float = 0.001
    press_depth: float = 0.001
    contact_force: float = 3.0
    search_radius: float = 0.0085
    grid: float = 0.0003
    contact_spread: float = 1e-5
    reading_sigma: float = 0.35
    reading_cap: float = 2.25
    probe_band: float = 2.5
    unsupported_depth: float = 0.003
    drop_depth: float = 0.0015
    insert_step: float = 0.01
    max_presses: int = 30
    #: The largest move (m) a learned residual on the probes adds to each
    #: probe the search chooses (the residual's base ``search_probes``); the
    #: search alone does not read it.
    probe_shift: float = 0.002

    def validate(self) -> "ForceSearchConfig":
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not v > 0:
                raise ValueError(f"ForceSearchConfig.{f.name} = {v!r}: must be positive")
        if int(self.max_presses) != self.max_presses:
            raise ValueError("ForceSearchConfig.max_presses must be an integer")
        return self


def pivot_length(config) -> float:
    """Distance (m) from the peg bottom to the fingers' pads' centre along the
    peg, about which a peg held by friction tilts in the hand; 0 when welded."""
    from diagrams.scenario import FingerGrasp
    from models.panda import FINGERTIP_Z
    from models.scenes.peg_hole import PEG_TOP_IN_HAND_Z
    if not isinstance(config.scenario.grasp, FingerGrasp):
        return 0.0
    return PEG_TOP_IN_HAND_Z + config.scene.peg_length - FINGERTIP_Z


def searching(config, probes: bool = False):
    """The task config observing what the search reads (the wrench and the
    tilt), and with ``probes`` the search's state (what a residual on its
    probes observes)."""
    observation = dataclasses.replace(config.observation, wrench=True, tilt=True, history=1,
                                      search=bool(probes))
    return dataclasses.replace(config, observation=observation).validate()


def AddForceGuidedSearch(builder, config, scene, observer, nominal, mixer, substepper,
                         residual: bool = False, probes: bool = False):
    """Add the search (config: a PegInHoleConfig observing wrench and tilt, its
    mixer in region mode) and wire it: the observer's observations, the
    nominal's proposal and region, the sub-stepper's step_done in; its a_l
    into the mixer, or with ``residual`` the sum of AddResidualOverSearch, or
    with ``residual`` and ``probes`` its a_l into the mixer and the learned
    residual into its probe_shift (AddResidualOnProbes).
    Returns (the system, the input port of the learned residual a_r or None)."""
    o, m = config.observation, config.mixer
    if not (o.wrench and o.tilt and o.history == 1):
        raise ValueError("the force search reads the wrench and the tilt: the task must "
                         "observe them (diagrams.peg_force_search.searching)")
    if m.mode != "region":
        raise ValueError(f"the force search acts through the region mixer (mode {m.mode!r})")
    s, c = config.scenario.substepper, config.force_search.validate()
    geometry = SearchGeometry(
        top=scene.hole_depth, lam=m.lam, pivot_length=pivot_length(config),
        peg_radius=scene.peg_diameter / 2, hole_radius=scene.hole_diameter / 2,
        inserted_below=(scene.hole_depth - m.inserted_depth if m.inserted_depth > 0
                        else -float("inf")),
        max_translation=s.max_translation, continue_threshold=s.continue_threshold)
    parameters = dataclasses.asdict(c)
    shift = parameters.pop("probe_shift")
    search = builder.AddNamedSystem("force_search", ForceGuidedSearch(
        geometry, time_step=config.scenario.plant_config.time_step,
        probe_shift=shift if residual and probes else 0.0, **parameters))
    builder.Connect(observer.GetOutputPort("observations"), search.GetInputPort("observations"))
    builder.Connect(nominal.GetOutputPort("a_n"), search.GetInputPort("a_n"))
    builder.Connect(nominal.GetOutputPort("region"), search.GetInputPort("region"))
    builder.Connect(substepper.GetOutputPort("step_done"), search.GetInputPort("step_done"))
    if not residual or probes:
        builder.Connect(search.GetOutputPort("a_l"), mixer.GetInputPort("a_l"))
    if not residual:
        return search, None
    if probes:
        return search, AddResidualOnProbes(builder, search)
    return search, AddResidualOverSearch(builder, search, mixer, m.residual_scale)


def AddResidualOnProbes(builder, search):
    """A learned residual on the search's probes: the first two components of
    a_r (6, in [-1, 1], as every residual's) into the search's probe_shift (a
    MatrixGain selecting them). Returns the input port of a_r."""
    select = builder.AddNamedSystem("probe_shift_select", MatrixGain(np.eye(2, 6)))
    builder.Connect(select.get_output_port(), search.GetInputPort("probe_shift"))
    return select.get_input_port()


def AddSearchObservations(builder, observer, search):
    """The observations of a residual on the probes: the observer's (18) then
    the search's search_state, one vector (a Multiplexer). Returns its output
    port."""
    from systems.peg_in_hole.force_guided_search import SEARCH_STATE_SIZE
    n = observer.GetOutputPort("observations").size()
    mux = builder.AddNamedSystem("search_observations", Multiplexer([n, SEARCH_STATE_SIZE]))
    builder.Connect(observer.GetOutputPort("observations"), mux.get_input_port(0))
    builder.Connect(search.GetOutputPort("search_state"), mux.get_input_port(1))
    return mux.get_output_port()


def AddResidualOverSearch(builder, search, mixer, scale: float):
    """A learned residual on top of the search: the mixer's a_l = clip(a_search
    + ``scale`` a_r, -1, 1), a_r in [-1, 1] (6; at ``scale`` 1 a full a_r moves
    the peg as far as the search's own full command). Drake primitives (Gain,
    Adder, Saturation). Returns the input port of a_r."""
    if not 0 < scale <= 1:
        raise ValueError(f"the residual's scale over the search must be in (0, 1] (got {scale})")
    gain = builder.AddNamedSystem("residual_scale", Gain(scale, 6))
    total = builder.AddNamedSystem("search_plus_residual", Adder(2, 6))
    clip = builder.AddNamedSystem("a_l_clip", Saturation(-np.ones(6), np.ones(6)))
    builder.Connect(search.GetOutputPort("a_l"), total.get_input_port(0))
    builder.Connect(gain.get_output_port(), total.get_input_port(1))
    builder.Connect(total.get_output_port(), clip.get_input_port())
    builder.Connect(clip.get_output_port(), mixer.GetInputPort("a_l"))
    return gain.get_input_port()
