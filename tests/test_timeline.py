"""Where the robot's time goes: the parts of the cycle, innermost first."""

import pytest

from rapidbaxter.timeline import OTHER, Timeline


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def test_time_goes_to_the_innermost_part_and_the_rest_is_other():
    clock = FakeClock()
    timeline = Timeline(clock.now)
    heard = []
    timeline.listeners.subscribe(heard.append)
    clock.t = 1.0  # before any part: other
    with timeline.part("left", "pregrasp"):
        clock.t = 1.5
        with timeline.part("left", "planning"):
            clock.t = 1.7
        clock.t = 3.0
        with timeline.part("left", "settle"):
            clock.t = 3.25
    clock.t = 4.0
    assert timeline.totals() == pytest.approx({"pregrasp": 1.8, "planning": 0.2, "settle": 0.25})
    parts = timeline.breakdown(run_seconds=4.0)
    assert parts[OTHER] == pytest.approx(1.75)
    assert sum(parts.values()) == pytest.approx(4.0)
    # The spans as they closed: the pre-grasp in two pieces around the planning (and,
    # on a loaded machine, a span of wall time alone as it resumes after the settle).
    assert [(s.part, s.start, s.end) for s in heard if s.end > s.start] == [
        ("pregrasp", 1.0, 1.5), ("planning", 1.5, 1.7), ("pregrasp", 1.7, 3.0),
        ("settle", 3.0, 3.25),
    ]  # fmt: skip


def test_arms_at_once_share_their_time_and_other_is_the_time_neither_was_busy():
    clock = FakeClock()
    timeline = Timeline(clock.now)
    with timeline.part("left", "approach"):
        clock.t = 2.0
        with timeline.part("right", "transport"):  # the right arm starts meanwhile
            clock.t = 3.0
        clock.t = 5.0  # the right arm's part ended at 3
    clock.t = 6.0
    parts = timeline.breakdown(run_seconds=6.0)
    # 2–3 s, both busy: half a second each; the parts add up to the run.
    assert parts["approach"] == pytest.approx(4.5) and parts["transport"] == pytest.approx(0.5)
    assert parts[OTHER] == pytest.approx(1.0)  # 5–6 s: nobody busy
    assert sum(parts.values()) == pytest.approx(6.0)
    assert timeline.totals() == pytest.approx({"approach": 5.0, "transport": 1.0})


def test_an_unknown_part_is_refused_with_the_list_of_parts():
    timeline = Timeline(FakeClock().now)
    with (
        pytest.raises(ValueError, match=r"unknown part 'lunch'.*approach"),
        timeline.part("left", "lunch"),
    ):
        pass


def test_motion_is_kept_per_arm_and_two_arms_moving_at_once_count_once():
    clock = FakeClock()
    timeline = Timeline(clock.now)
    timeline.moved("left", 1.5)
    clock.t = 1.5
    timeline.moved("left", 0.5)
    assert timeline.motion == {"left": 2.0}
    timeline.moved("right", 1.0)  # 1.5–2.5 s, beside the left's 1.5–2.0 s
    assert timeline.motion_union() == pytest.approx(2.5)
