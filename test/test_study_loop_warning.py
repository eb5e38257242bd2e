"""The line after each trial on the sim's control loop: quiet under the 1 % budget; over it, what
to try, naming only what this session runs (the view's options with a view, the simulated
participant's own share of the late cycles when it drives)."""

from actionmap_teleop.study.session import describe_loop

HINT = "the simulated participant decides in the control loop's process"


def test_under_the_budget_the_line_only_counts() -> None:
    line = describe_loop({"cycles": 1400, "late_cycles": 7}, view=True, simulated_user=True)
    assert line == "control loop: 7 of 1400 cycles late (0.5 %)"


def test_over_the_budget_a_joystick_session_is_told_to_close_other_programs() -> None:
    line = describe_loop({"cycles": 1400, "late_cycles": 280}, view=False)
    assert "280 of 1400 cycles late (20.0 %), over the 1 % budget" in line
    assert "close other programs" in line and HINT not in line and "--view-size" not in line


def test_over_the_budget_a_simulated_participant_is_named_as_a_cause() -> None:
    line = describe_loop({"cycles": 1400, "late_cycles": 280}, view=True, simulated_user=True)
    assert "--no-view or a smaller --view-size" in line
    assert HINT in line and "study_sim --lockstep" in line
