"""Looking until the estimate is steady: early when it is, to the limit when it is not."""

import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.perception import KnownEnvironment, PerceivedObject, look_until_steady


class SteppingClock:
    """A clock whose waits step 10 ms at a time, feeding the world a new image every
    100 ms from ``estimate(t)``."""

    def __init__(self, world: KnownEnvironment, estimate) -> None:
        self.t, self.world, self.estimate = 0.0, world, estimate

    def now(self) -> float:
        return self.t

    def wait_until(self, predicate, timeout) -> bool:
        end = self.t + timeout
        while self.t < end - 1e-9:
            self.t = round(self.t + 0.01, 6)
            if abs(self.t * 10 - round(self.t * 10)) < 1e-6:  # an image every 0.1 s
                self.world.replace([_piece(self.estimate(self.t), self.t)])
            if predicate():
                return True
        return False


def _piece(x: float, seen: float) -> PerceivedObject:
    return PerceivedObject(40, "piece_40", "blue", (0.03, 0.06, 0.02),
                           Pose(np.array([x, 0.0, 0.0])), seen, "left")  # fmt: skip


def test_a_converging_estimate_ends_the_look_early_with_little_left_to_come():
    world = KnownEnvironment()
    world.replace([_piece(0.0, 0.0)])
    # A moving average closing 30 % of a 10 mm gap at each image.
    clock = SteppingClock(world, lambda t: 0.010 * (1 - 0.7 ** round(t * 10)))
    seen = look_until_steady(world, 40, clock, at_most=2.0)
    assert seen is not None
    assert 0.3 <= clock.t < 2.0
    assert abs(0.010 - seen.position[0]) < 0.001  # under 1 mm left


def test_a_restless_estimate_is_watched_to_the_limit_and_a_lost_one_is_none():
    world = KnownEnvironment()
    world.replace([_piece(0.0, 0.0)])
    clock = SteppingClock(world, lambda t: 0.003 * (round(t * 10) % 2))  # 3 mm flicker
    assert look_until_steady(world, 40, clock, at_most=1.0) is not None
    assert abs(clock.t - 1.0) < 1e-6
    assert look_until_steady(world, 41, clock, at_most=0.5) is None


def test_a_stop_ends_the_look_at_once():
    world = KnownEnvironment()
    clock = SteppingClock(world, lambda t: 0.0)
    look_until_steady(world, 40, clock, at_most=1.0, stop=lambda: True)
    assert clock.t == 0.01


def test_a_look_waits_until_the_markers_it_shows_are_accepted():
    """A marker seen in fewer images in a row than the filter wants is in neither the
    world model nor the planning scene; the look goes on until it is accepted."""
    from rapidbaxter.perception import PerceptionService, look_until_accepted
    from rapidbaxter.robot import SimRobot

    robot = SimRobot("rainbow", seed=0, realism="ideal")
    perception = PerceptionService(robot).start()
    try:
        cache = perception.caches["right_hand_camera"]
        since = robot.clock.now()
        robot.clock.wait_until(lambda: bool(cache.tracks), 2.0)
        waiting = {m for m, t in cache.tracks.items() if not t.accepted}
        assert waiting  # seen once: not accepted yet
        assert not waiting & {o.marker_id for o in perception.world.objects()}
        assert not perception.looked("right", since)
        assert look_until_accepted(perception, "right", since, at_most=2.0)
        assert waiting <= {o.marker_id for o in perception.world.objects()}
        assert perception.looked("right", since)
    finally:
        perception.stop()
        robot.close()
