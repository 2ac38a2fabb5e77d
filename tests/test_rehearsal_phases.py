"""diagrams.rehearsal.phase_segments: the runs of equal phase in a per-tick
record, as tools/rehearsal_study.py --phases reports them (docs/hardware.md)."""

from diagrams.rehearsal import phase_segments


def test_runs_of_equal_phase_by_hand():
    ticks = [0, 1, 2, 3, 4, 5, 6]
    phases = [0, 1, 1, 1, 3, 3, 1]
    widths = [0.08, 0.07, 0.05, 0.042, 0.03, 0.0297, 0.0297]
    # phase 0 at tick 0 (1 tick), phase 1 ticks 1-3 (3), phase 3 ticks 4-5 (2),
    # phase 1 again at tick 6 (1); each with the width read at its last tick.
    assert phase_segments(ticks, phases, widths) == [
        [0, 0, 1, 0.08], [1, 1, 3, 0.042], [3, 4, 2, 0.0297], [1, 6, 1, 0.0297]]


def test_ticks_need_not_start_at_zero_and_widths_are_optional():
    assert phase_segments([10, 11, 13], [2, 2, 2]) == [[2, 10, 4, None]]
    assert phase_segments([], []) == []
